# msact_recorder: demonstration recording (tick alignment, episode state machine, LCM service,
# terminal session), log import, replay, repair, dataset tools, the recording benchmark, and
# msact-recorder's subcommands (app.h; main.cc only parses flags).
find_package(nlohmann_json REQUIRED)

add_library(msact_recorder
  bench_command.cc
  dataset_tools.cc
  import_command.cc
  live_commands.cc
  log_import.cc
  quality_report.cc
  recorder.cc
  recorder_bench.cc
  recorder_flags.cc
  recorder_service.cc
  repair.cc
  repair_command.cc
  replay.cc
  replay_command.cc
  terminal_session.cc
  tick_assembler.cc)
target_link_libraries(msact_recorder
  PUBLIC msact_common
  PRIVATE nlohmann_json::nlohmann_json msact_project_options)

add_executable(msact-recorder main.cc)
target_link_libraries(msact-recorder PRIVATE msact_recorder msact_project_options)

add_executable(msact-dataset dataset_main.cc)
target_link_libraries(msact-dataset PRIVATE msact_recorder msact_project_options)
