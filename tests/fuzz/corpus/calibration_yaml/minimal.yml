%YAML:1.0
---
image_width: 256
image_height: 243
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 125., 0., 128., 0., 125., 121., 0., 0., 1. ]
D1: [ 0., 0., 0., 0. ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: f
   data: [ 125., 0., 128., 0., 125., 121., 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 8
   dt: d
   data: [ 0.1, 0., 0., 0., 0., 0., 0., 0. ]
R: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T: [ -0.1, 0., 0. ]
T_rover_leftcam: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0.5, 0., 0., 0., 1. ]
