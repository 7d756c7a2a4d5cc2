spherecal_cell: 1
setup: eye-to-hand
sphere:
  radius: 15
  center: [0, 25, 145]
  estimate_center: true
  facing: [0, 0.169906916508, 0.985460115744]
scanner:
  near: {z: 20, x: [-12, 12]}
  far: {z: -20, x: [-20, 20]}
  points: 800
  noise: 0.006
  receiver: [0, -30, 80]
  min_visible: 0.8
nominal:
  translation: [1667.784, 668.698, 1471.907]
  quaternion: [0.655444554463, -0.655444554463, 0.265315728943, -0.265315728943]
  uncertainty: {translation_mm: 3, rotation_deg: 1}
robot:
  reach:
    min: [1081.69597998, 83.0666051181, 871.907]
    max: [2281.69597998, 1283.06660512, 2071.907]
  reference: {quaternion: [0.749021451464, -0.472606199564, 0.457587074924, -0.0788943232628]}
  tilt_max_deg: [25, 25, 60]
  position_sigma: 0.02
  rotation_sigma_deg: 0.003
  solver_sigma: 0.05
section_band: [0.3, 0.95]
max_incidence_deg: 75
poses: 20
convention: quaternion
program: abb-rapid
