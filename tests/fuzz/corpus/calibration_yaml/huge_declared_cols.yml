%YAML:1.0
---
image_width: 256
image_height: 243
M1: !!opencv-matrix
   rows: 3
   cols: 2000000000
   dt: d
   data: [ 1., 0., 1., 0., 1., 1., 0., 0., 1. ]
