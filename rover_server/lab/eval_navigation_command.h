#pragma once

namespace CLI {
class App;
}

namespace rover {

// `rover_lab eval navigation` (random obstructed yards, or the thesis's two goal trials, figs.
// 4.11-4.12) and `rover_lab eval roaming` (a dense rock field): the server's goto and roam
// routines closed-loop on the simulated rover.
void AddEvalNavigationCommands(CLI::App& eval);

}  // namespace rover
