#pragma once

namespace CLI {
class App;
}

namespace rover {

// `rover_lab calibrate`: stereo calibration from target image pairs (thesis 4.2),
//   --pattern chessboard:COLSxROWS:SQUARE_M | dots:COLSxROWS:SPACING_M
//   --left 'GLOB' --right 'GLOB' (paired in sorted order) --out calib.yml [--model radial3|radial2|rational]
// writes OpenCV YAML (M1 D1 M2 D2 R T E F, image size, R1 R2 P1 P2 Q, quality figures) and prints
// the rms reprojection error; --json prints {"rms_px", "epipolar_error_px", "views_used",
// "views_rejected", ...}. Bad input exits 2 naming the file, and nothing is written.
void AddCalibrateCommand(CLI::App& app);

}  // namespace rover
