#pragma once

namespace CLI {
class App;
}

namespace rover {

// `rover_lab load --observers N --duration S [--json]`: starts rover_server (the binary beside
// rover_lab) over TLS with the development PKI (or --ca/--server-cert/--server-key and the client
// files), streaming telemetry and stereo pairs at the camera's rate, connects N observers and one
// commander, and measures the commander's ack latency (p50, p99), acks lost, observers cut off,
// and the server's CPU and RSS over time (docs/security.md).
void AddLoadCommand(CLI::App& app);

}  // namespace rover
