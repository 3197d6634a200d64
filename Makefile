# Quick start on a fresh Debian 12 machine:
#   make demo   installs what is missing, builds, decodes a real VLP-16 capture, then simulates
#               the small scenario and localizes its test scans end to end
#   make test   same set-up, then the whole test suite
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
DATA ?= ../shared/data
DEBS = cmake ninja-build g++ pkg-config libboost-dev libpcap-dev libyaml-cpp-dev libcli11-dev \
       libgtest-dev libgmock-dev libbenchmark-dev libeigen3-dev libnanoflann-dev libpng-dev \
       nlohmann-json3-dev pybind11-dev python3-dev python3-numpy python3-pytest

.PHONY: deps build demo test clean

deps:
	@missing=$$(for p in $(DEBS); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:" $$missing; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi

build: deps
	cmake -S . -B $(BUILD) -G Ninja $(CMAKE_FLAGS)
	cmake --build $(BUILD) -j $(JOBS)

# The end-to-end demo on the simulator's `small` scenario (docs/localization.md): simulate the
# site and its recordings, learn the intensity calibration from the calibration drive and score
# it against the truth, build the place database from the mapping drive, fit the voting model on
# the training scans, and localize the three test sets (table on stdout; results.json, scans.csv,
# profile.png, map.png and a picture per failed scan in plots/, all in $(DEMO)/results), then one
# test scan through the on-vehicle runtime
# (`ishot replay`: the staged pipeline, one JSON pose line; replay.csv). About 3 minutes on 2
# cores. Before it, one real VLP-16 capture is decoded (the driver on data nobody here made).
DEMO ?= $(BUILD)/demo
SEED ?= 1
ISHOT = $(BUILD)/tools/ishot

demo: build
	$(ISHOT) info $(DATA)/real/veloview-vlp16/vlp-16-test-90deg-1-50-frames.pcap
	$(ISHOT) decode $(DATA)/real/veloview-vlp16/vlp-16-test-90deg-1-50-frames.pcap \
	  --calibration $(DATA)/real/veloview-vlp16/VLP-16.xml --out $(DEMO)/real-frames --format pcd
	rm -rf $(DEMO)/small $(DEMO)/results
	$(ISHOT) simulate --scenario small --seed $(SEED) --out $(DEMO)/small
	$(ISHOT) calibrate-intensity $(DEMO)/small/calibration/drive.pcap --quiet \
	  --mount $(DEMO)/small/calibration/mount.yaml \
	  --trajectory $(DEMO)/small/calibration/trajectory.tum --out $(DEMO)/intensity.yaml
	$(ISHOT) eval-calibration $(DEMO)/intensity.yaml $(DEMO)/small/truth/intensity.yaml
	$(ISHOT) build-map --recording $(DEMO)/small/map --intensity $(DEMO)/intensity.yaml \
	  --out $(DEMO)/map.ishotdb
	$(ISHOT) fit-model --db $(DEMO)/map.ishotdb --intensity $(DEMO)/intensity.yaml \
	  --scans $(DEMO)/small/train --out $(DEMO)/model.yaml
	$(ISHOT) eval-localization --db $(DEMO)/map.ishotdb --model $(DEMO)/model.yaml \
	  --intensity $(DEMO)/intensity.yaml --out $(DEMO)/results --plots \
	  --scans $(DEMO)/small/test/gator $(DEMO)/small/test/pole $(DEMO)/small/test/occlusion \
	  $(DEMO)/small/test/offroute $(DEMO)/small/test/changed $(DEMO)/small/test/dual
	$(ISHOT) plot-map $(DEMO)/map.ishotdb --out $(DEMO)/results/map.png
	$(ISHOT) replay $(DEMO)/small/test/gator/scan_000.pcap --db $(DEMO)/map.ishotdb \
	  --model $(DEMO)/model.yaml --intensity $(DEMO)/intensity.yaml --no-health \
	  --pose-file $(DEMO)/results/replay.csv

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

clean:
	rm -rf $(BUILD)
