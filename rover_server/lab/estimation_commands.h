#pragma once

namespace CLI {
class App;
}

namespace rover {

// `rover_lab register`: Zhang's registration of two PLY clouds (thesis 3.3.1).
void AddRegisterCommand(CLI::App& app);
// `rover_lab eval localization`: the thesis's localization trials in the simulated yard.
void AddEvalLocalizationCommand(CLI::App& eval);

}  // namespace rover
