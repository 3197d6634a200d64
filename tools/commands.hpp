#pragma once
// Each subcommand registers itself on the root CLI11 app. Definitions live in cmd_<name>.cpp.
#include <CLI/CLI.hpp>

namespace ishot::tools {

void add_info_command(CLI::App& app);
void add_decode_command(CLI::App& app);
void add_record_command(CLI::App& app);
void add_simulate_command(CLI::App& app);
void add_stream_command(CLI::App& app);
void add_assemble_command(CLI::App& app);
void add_calibrate_intensity_command(CLI::App& app);
void add_eval_calibration_command(CLI::App& app);
void add_plot_calibration_command(CLI::App& app);
void add_plot_model_command(CLI::App& app);
void add_eval_descriptors_command(CLI::App& app);
void add_db_info_command(CLI::App& app);
void add_plot_map_command(CLI::App& app);
void add_build_map_command(CLI::App& app);
void add_fit_model_command(CLI::App& app);
void add_localize_command(CLI::App& app);
void add_eval_localization_command(CLI::App& app);
void add_run_commands(CLI::App& app);  // run, replay

}  // namespace ishot::tools
