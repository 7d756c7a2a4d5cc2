spherecal_dataset: 1
setup: eye-to-hand
units: mm
sphere:
  radius: 15
center_side: +y
poses:
  file: poses.csv
  convention: quaternion
