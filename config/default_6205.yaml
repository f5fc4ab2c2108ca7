# Default scenario: simulated SKF 6205 (CWRU drive end) at 1800 rpm and 2 kN with a 2 mm
# outer-race spall, streamed at 51.2 kHz and monitored by the estimator.
# ros2 run bearing_health vibration_source --ros-args --params-file default_6205.yaml
# ros2 run bearing_health defect_estimator --ros-args --params-file default_6205.yaml
/**/vibration_source:
  ros__parameters:
    mode: simulate
    bearing: '6205'
    shaft_rpm: 1800.0
    radial_load_n: 2000.0
    defect_length_mm: 2.0
    defect_depth_mm: 0.3
    defect_angle_deg: 0.0
    fs_hz: 51200.0
    chunk_samples: 4096
    sensor_id: 0
    seed: 0
/**/defect_estimator:
  ros__parameters:
    bearing: '6205'
    bearing_id: drive_end
    window_s: 1.0
    period_s: 1.0
    warn_size_mm: 1.0
    error_size_mm: 3.0
    stale_timeout_s: 3.0
