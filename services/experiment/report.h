#pragma once

#include <string>

#include "services/experiment/protocol.h"

namespace msact::experiment {

/// Writes, into the protocol's output directory, what its stages produced so far:
///   report.md          per-stage success with 99% Wilson intervals and two-sided Fisher exact
///                      tests (msact vs each other variant, final stage), success under every
///                      disturbance, success vs training step, latency, the protocol and the
///                      wall time of every stage; stages not run yet are listed as such
///   results.json       the same figures, machine-readable
///   learning_<task>.png  final-stage success vs training step, one curve per variant
///   loss_<task>.png      validation loss vs step, one curve per variant
/// Reads stage outputs only (summary.json, metrics.csv, stage.json): safe while a run goes on.
/// @throws ProtocolError when a stage directory belongs to another protocol.
void WriteReport(const Protocol& protocol);

}  // namespace msact::experiment
