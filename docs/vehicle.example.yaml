# vehicle.yaml: settings of the on-vehicle runtime (`ishot run --config vehicle.yaml`).
# Read by config/vehicle_yaml.cpp into config::VehicleConfig (config/vehicle_config.hpp).
# Every value shown is the default, except map.db and map.mount, which have none and are required.
# Any key may be left out (it keeps its default); an unknown key or a value of the wrong type is
# refused with a message naming it. Relative paths (map:, sensor.calibration, outputs.pose_file)
# are relative to this file's folder, not to the working directory.
format: ishot-vehicle
version: 1

map:
  db: map.ishotdb    # required: the place database (ishot build-map --out)
  mount: mount.yaml  # required: this vehicle's mount YAML (docs/sim-sensor.md "Mount YAML")
  model: ""          # voting model (ishot fit-model --out); empty: plain vote counting
  intensity: ""      # intensity LUT (ishot calibrate-intensity); required when the map is ISHOT-C

sensor:
  bind_address: 0.0.0.0     # IPv4 address of the interface the sensor sends to; 0.0.0.0: any
  lidar_port: 2368          # UDP port of the LiDAR data packets (Velodyne factory default)
  encoder_port: 2370        # UDP port of the mount encoder datagrams (docs/encoder.md); != lidar_port
  model: vlp16              # vlp16, puck-lite, puck-hires, hdl32e or vlp32c
  calibration: ""           # Velodyne calibration XML; empty: the model's built-in table
  receive_buffer_bytes: 16777216  # bytes, SO_RCVBUF per socket (16 MiB; >= 65536; docs/live.md)

# Fixed at start-up: overflow is counted and dropped, never a reallocation.
capacities:
  packets_in_flight: 8192     # datagrams between the receive and assembly stages (64..4194304);
                              # ~1,900/s for a VLP-16 + 1 kHz encoder, so ~4 s of slack
  points_per_scan: 1500000    # points of one assembled scan (10000..50000000); a bigger scan is
                              # discarded as overflow (2 turns at 0.5 rev/s of a VLP-16: 1.2 M)
  max_keypoints: 0            # keypoints used per scan, at most; 0: all ISS-BR keypoints
  results_in_flight: 64       # localizations waiting for the output thread (>= 1)

# Thread names (at most 15 characters are kept), CPU pinning (-1: none) and SCHED_FIFO priority
# (1..99; 0: normal scheduling; needs CAP_SYS_NICE, else a warning and normal priority).
threads:
  receive:
    name: ishot-rx
    cpu: -1
    fifo_priority: 0
  assemble:
    name: ishot-asm
    cpu: -1
    fifo_priority: 0
  localize:
    name: ishot-loc
    cpu: -1
    fifo_priority: 0
  workers: 2             # threads of the localize stage's pool, its own thread included (1..64)
  first_worker_cpu: -1   # pin pool worker k to CPU first_worker_cpu + k - 1; -1: no pinning
  lock_memory: false     # mlockall at start-up so the pipeline does not page-fault (warns when
                         # not permitted)

outputs:
  json_stdout: true      # one JSON line per localization on stdout
  pose_file: ""          # poses written to this file, format by extension: .csv or .tum; empty: none
  udp: ""                # "IPv4:port" receiving one datagram per localization; empty: none
  health_period_s: 1.0   # seconds between health lines on stderr; 0: only at exit

# The localizer (localizer/localize/localizer.hpp).
localize:
  seed: 1                # keypoint order; the same seed gives the same pose bit for bit
  xi: 0.15               # posterior probability in (0, 1) that ends voting early (the paper's
                         # xi_v, Sec. IV-D; 15 % in Sec. V-C)
  max_candidates: 120    # places verified per scan, at most (>= 1)
  rotations: 2           # mount turns per assembled scan (1..100; the paper: 2)
  max_range_m: 40.0      # metres: scan range cut around the viewpoint (> 0)
  dense_residual_m2: 0.005  # m^2: ICP residual gate of the second try of a scan with < 60
                           # keypoints (> 0; sensor-dependent: true poses fit at ~0.001 on the
                           # simulated VLP-16, ~0.006 on KITTI's HDL-64)
  max_free_space_violation: 0.08  # share [0, 1] of the place's points in view that may lie where
                                  # the scan saw through (1 = no test)
  min_weakest_constraint: 0.003   # share [0, 1] of full constraint ICP's weakest direction needs
                                  # (0 = no test; a corridor's length is ~0)
  competitors: 3         # rival places over 10 m away verified after an accepted pose; one that
                         # fits too makes the scan ambiguous (0..100; 0 = no test)
  search_every_scan: true  # the correlative search for every scan that fails its verifications
  rest_of_map: true  # then every place not verified: verified, densely verified, searched
  search_fit_ratio: 5.0  # the search's ICP residual gate, at most this x the map's fit level
                         # (>= 0; 0 = search_residual_m2 alone)
  search_residual_m2: 0.03  # m^2: the search's ICP residual gate (> 0)
  time_budget_ms: 1000   # ms: one scan's localization at most; on expiry the pose accepted so
                         # far, else "budget exhausted" (>= 0; 0 = unbounded)

warmup_scans: 1          # scans that warm the pipeline up (first-time allocations) before
                         # allocations are counted (>= 0)
