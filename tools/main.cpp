#include <CLI/CLI.hpp>

#include <exception>
#include <iostream>
#include <string>

#include "ishot/version.hpp"
#include "tools/commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"ishot: LiDAR global localization for ground vehicles (VLP-16 on a spinning mount)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("ishot ") + ishot::version());
  ishot::tools::add_info_command(app);
  ishot::tools::add_decode_command(app);
  ishot::tools::add_record_command(app);
  ishot::tools::add_simulate_command(app);
  ishot::tools::add_stream_command(app);
  ishot::tools::add_assemble_command(app);
  ishot::tools::add_calibrate_intensity_command(app);
  ishot::tools::add_eval_calibration_command(app);
  ishot::tools::add_plot_calibration_command(app);
  ishot::tools::add_plot_model_command(app);
  ishot::tools::add_eval_descriptors_command(app);
  ishot::tools::add_db_info_command(app);
  ishot::tools::add_plot_map_command(app);
  ishot::tools::add_build_map_command(app);
  ishot::tools::add_fit_model_command(app);
  ishot::tools::add_localize_command(app);
  ishot::tools::add_eval_localization_command(app);
  ishot::tools::add_run_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {  // a command's own failure: its code (2 = bad input)
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    // --help prints and exits 0; a bad flag or value prints CLI11's message and is bad input (2),
    // as every command's --help promises, not CLI11's internal codes (105, 106, ...).
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    std::cerr << "ishot: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
