#pragma once

namespace CLI {
class App;
}

namespace rover {

// Adds `sim render` to rover_lab: renders what the simulated cameras see with the rover at a pose
// in a world file and writes the images with their truth:
//   left.png right.png        the navigation pair (8-bit grayscale)
//   left_depth.png            uint16 z-depth in millimetres in the left camera frame, 0 = none (sky)
//   left_depth_color.png      the same, colour-mapped for people (log scale 0.2-8 m, sky black)
//   left_points.yml           the left camera's per-pixel 3D points (CV_32FC3, metres, NaN = sky)
//   left_ids.png              uint16 rock id per pixel, 0 = soil or sky
//   calibration.yml           the rig of the rendered resolution (M1 D1 M2 D2 R T E F)
//   sky.png                   the overhead camera with the rover drawn at the pose
//   chessboard_{left,right}.png  with --chessboard: a calibration board held in front of the pair
// Bad input (no such world, malformed pose, unwritable directory) prints a sentence and exits 2.
void AddSimRenderCommand(CLI::App& app);

}  // namespace rover
