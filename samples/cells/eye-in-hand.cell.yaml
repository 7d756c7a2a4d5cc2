spherecal_cell: 1
setup: eye-in-hand
sphere:
  radius: 15
  center: [1400, 300, 350]
  estimate_center: true
  facing: [0, 0, 1]
scanner:
  near: {z: 60, x: [-12, 12]}
  far: {z: 100, x: [-20, 20]}
  points: 800
  noise: 0.006
  receiver: [0, 30, 0]
  min_visible: 0.8
nominal:
  translation: [0, 60, 120]
  quaternion: [0.991444861374, 0, 0, 0.13052619222]
  uncertainty: {translation_mm: 3, rotation_deg: 1}
robot:
  reach:
    min: [800, -300, -250]
    max: [2000, 900, 950]
  reference: {quaternion: [6.07084888006e-17, 0.991444861374, 0.13052619222, -7.99242417536e-18]}
  tilt_max_deg: [25, 25, 60]
  position_sigma: 0.02
  rotation_sigma_deg: 0.003
  solver_sigma: 0.05
section_band: [0.3, 0.95]
max_incidence_deg: 75
poses: 20
convention: quaternion
program: abb-rapid
