#pragma once

namespace CLI {
class App;
}

namespace rover {

// `rover_lab sky`: the sky camera's ground truth (thesis 4.3).
//   sky calibrate --views mats.txt --camera-height-m H --out sky.textproto
//       floor-mat images listed with their placements ("image x_m y_m yaw_deg") -> the cubics and
//       the fine model (proto SkyCameraCalibration, text format); prints the fits' residuals
//   sky locate --calib sky.textproto --image sky.png --seed x,y,yaw_deg [--estimate x,y,yaw_deg]
//       [--overlay-out overlay.png]
//       the rover's ground-truth pose from its white cross, searched around the seed
// --json on both. Bad input exits 2 naming the file; nothing is written half-way.
void AddSkyCommand(CLI::App& app);

}  // namespace rover
