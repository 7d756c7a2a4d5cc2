spherecal_dataset: 1
setup: eye-in-hand
units: m
sphere: {radius: 0.015, center: [0.1, 0.2, 0.3]}
center_side: auto
poses: {file: poses.csv, convention: kuka}
