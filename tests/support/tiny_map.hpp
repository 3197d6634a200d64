#pragma once
// The tiny simulated scenario (seed 3) with its map, made once per build tree by the real
// `ishot` commands (simulate -> calibrate-intensity -> build-map -> fit-model, ~15 s) and shared
// by the test processes after that: ctest runs every test case as its own process, and each
// would otherwise pay for it again. Made under an flock in <build>/test-cache, in a scratch
// folder renamed into place when complete, so parallel cases neither collide nor see half of it.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

#include "tests/support/run_ishot.hpp"

namespace ishot::test {

struct TinyMap {
  std::filesystem::path dir;  // the scenario (test/, train/, ...) and the files below
  std::filesystem::path db, model, intensity;
  std::string log;  // the commands' output when making it failed
  [[nodiscard]] bool ok() const { return !db.empty(); }
  // --db --model --intensity for localize / replay.
  // Unbounded time: the tests compare poses bit for bit, and a sanitizer build spends several
  // times the CLI's default budget.
  [[nodiscard]] std::string map_args() const {
    return "--db " + db.string() + " --model " + model.string() + " --intensity " +
           intensity.string() + " --time-budget-ms 0";
  }
};

inline TinyMap tiny_map() {
  namespace fs = std::filesystem;
  TinyMap m;
  const fs::path cache = ishot_binary().parent_path().parent_path() / "test-cache";
  const fs::path done = cache / "tiny-seed3";
  std::error_code ec;
  fs::create_directories(cache, ec);
  const int lock = ::open((cache / "tiny-seed3.lock").c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (lock >= 0) ::flock(lock, LOCK_EX);
  if (!fs::exists(done / "model.yaml")) {
    const fs::path work = cache / ("tiny-seed3.making-" + std::to_string(::getpid()));
    fs::remove_all(work, ec);
    const auto step = [&](const std::string& args) {
      const CommandResult r = run_ishot(args);
      m.log += "$ ishot " + args + "\n" + r.out;
      return r.exit_code == 0;
    };
    const std::string w = work.string();
    const bool made =
        step("simulate --scenario tiny --seed 3 --out " + w) &&
        step("calibrate-intensity " + w + "/calibration/drive.pcap --mount " + w +
             "/calibration/mount.yaml --trajectory " + w +
             "/calibration/trajectory.tum --quiet --out " + w + "/intensity.yaml") &&
        step("build-map --recording " + w + "/map --intensity " + w +
             "/intensity.yaml --threads 2 --out " + w + "/map.ishotdb") &&
        step("fit-model --db " + w + "/map.ishotdb --scans " + w + "/train --intensity " + w +
             "/intensity.yaml --threads 2 --out " + w + "/model.yaml");
    if (made) fs::rename(work, done, ec);
    if (!made || ec) {
      if (lock >= 0) ::close(lock);
      return m;
    }
  }
  if (lock >= 0) ::close(lock);
  m.dir = done;
  m.db = done / "map.ishotdb";
  m.model = done / "model.yaml";
  m.intensity = done / "intensity.yaml";
  return m;
}

}  // namespace ishot::test
