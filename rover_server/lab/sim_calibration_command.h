#pragma once

namespace CLI {
class App;
}

namespace rover {

// Adds to `rover_lab sim` the rendered fixtures a calibration is made from:
//   calibration-views  a target (chessboard or dot grid) held in front of the simulated
//                      navigation pair in N seeded positions: left_NN.png right_NN.png, the true
//                      rig (true_rig.yml) and each view's target pose (target_poses.yml)
//   sky-views          the 9 x 9 floor mat (thesis 4.3) laid over the bare yard on a grid of
//                      positions, seen by the sky camera: sky_NNN.png and mats.txt
//                      ("image x_m y_m yaw_deg" per line, the placements a lab would measure)
// Bad input exits 2 with a sentence naming the file.
void AddSimCalibrationCommands(CLI::App& sim);

}  // namespace rover
