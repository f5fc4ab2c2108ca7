# Cylindrical roller bearing: simulated 209 CRB (Harris & Kotzalas) at 1500 rpm and 5 kN
# with a 3 mm outer-race spall.
/**/vibration_source:
  ros__parameters:
    mode: simulate
    bearing: nu209
    shaft_rpm: 1500.0
    radial_load_n: 5000.0
    defect_length_mm: 3.0
    defect_depth_mm: 0.3
    fs_hz: 51200.0
    chunk_samples: 4096
/**/defect_estimator:
  ros__parameters:
    bearing: nu209
    bearing_id: nu209
    window_s: 1.0
    period_s: 1.0
    warn_size_mm: 1.5
    error_size_mm: 4.0
    stale_timeout_s: 3.0
