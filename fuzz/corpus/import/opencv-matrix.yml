%YAML:1.0
profile: !!opencv-matrix
  rows: 1
  cols: 4
  dt: 2d
  data: [1, 2, 3, 4, 5, 6, 7, 8]
