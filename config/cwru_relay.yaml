# CWRU relay: publish a Case Western Reserve University drive-end recording (48 kHz, SKF 6205,
# acceleration in g) in real time, looping, and monitor it. Set input_path to a CWRU file, e.g.
#   --ros-args --params-file cwru_relay.yaml \
#     -p input_path:=../shared/data/cwru/1797_OR@6_21_DE48.npz
/**/vibration_source:
  ros__parameters:
    mode: relay
    input_path: ''
    channel: DE
    input_fs_hz: 48000.0
    units: g
    relay_shaft_rpm: 1797.0
    relay_load_n: 0.0
    loop: true
    rate_factor: 1.0
    chunk_samples: 4096
/**/defect_estimator:
  ros__parameters:
    bearing: '6205'
    bearing_id: cwru_drive_end
    window_s: 2.0
    period_s: 1.0
    shaft_rpm: 1797.0
    warn_size_mm: 0.15
    error_size_mm: 0.6
    stale_timeout_s: 3.0
