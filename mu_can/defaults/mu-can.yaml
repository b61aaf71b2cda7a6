# mu_can default configuration: the reference vehicle of the project's own dbc/ files.
# Used by `mu-can replay`, `demo` and `check-config` without --config. Copy it to
# /etc/mu-can/mu-can.yaml (read by `mu-can run`) and adapt it to the car.
#
# Paths are relative to this file. Units are SI unless a key says otherwise. Axes follow
# ISO 8855: x forward, y left, z up; yaw rate and steering angle positive to the left.

dbc: ../dbc/reference_vehicle.dbc  # the car's DBC: one path or a list, loaded into one database;
                                   # mu_can's own output DBC (dbc/) is always added, unlisted
bus:                               # passed to can.Bus(**bus); not used by replay
  interface: socketcan             # default {}: python-can's own configuration (~/.canrc)
  channel: can0
rate_hz: 100                       # estimator loop rate, 10..2000 Hz (default 100)
vehicle:                           # all keys required but the two marked optional
  mass_kg: 1650                    # 300..4500
  yaw_inertia_kgm2: 3234           # 100..15000, and 0.4..2.0 x mass_kg * a * b
  cg_to_front_axle_m: 1.40         # a, 0.3..3.5; wheelbase a + b 1.5..4.5 m
  cg_to_rear_axle_m: 1.65          # b, 0.3..3.5
  track_front_m: 1.57              # 0.8..2.2
  track_rear_m: 1.57               # 0.8..2.2
  cg_height_m: 0.53                # 0.2..1.5
  wheel_radius_m: 0.353            # rolling radius, 0.15..0.6
  steering_ratio: 16.0             # steering-wheel angle / road-wheel angle, 5..30
  driven_axle: front               # front | rear | all
  roll_stiffness_share_front: 0.6  # optional, 0.2..0.8: front share of the lateral load
                                   # transfer (default b / l, eq. 5's static split)
  drag_area_m2: 0.65               # optional, 0..3: C_d A, the aerodynamic drag in the
                                   # a_x row (default 0, as eq. 1)
tyre:                              # optional: without it the generic 20 / 18 as priors;
                                   # with it, the two stiffnesses required, the rest optional
  longitudinal_stiffness_per_load: 20.0   # C_x / F_z  (1 per unit slip), 2..100
  cornering_stiffness_per_load: 18.0      # C_y / F_z  (1 per rad), 2..60
  nominal_load_n: 4045                    # 1000..12000 N: where the stiffnesses hold
  longitudinal_load_sensitivity: 0.05     # 0..0.9: stiffness per load c (1 - q dfz),
  cornering_load_sensitivity: 0.2         # dfz = (F_z - nominal) / nominal (default 0)
  rolling_resistance_coefficient: 0.012   # 0..0.05: f_r, a free wheel's drag per load; its
                                          # slip is taken off the wheels' v_x (default 0)
  # stiffness_std: 0.35   # 0..1: the stiffnesses' relative std as a prior, learnt per axle
                          # (default 0.35 for Dugoff's curve, 0 with the curves below)
  # shape_error_share: 0.1  # 0..0.5: the force shape's error per mu, a floor under the std
                          # (default 0.1 for Dugoff's curve, 0 with the curves below)
  # Force shape over the normalised slip demand d = c slip / mu (the linear force over the
  # peak): [d, F / (mu F_z)] pairs from a pure-slip rig sweep at the nominal load, peak 1.
  # Give both curves or neither; without them the shape is Dugoff's (eqs. 2-3). These are
  # the reference sedan's tyres.
  longitudinal_curve: [[0.25, 0.2465], [0.5, 0.4725], [0.75, 0.6616], [1, 0.8049],
      [1.25, 0.9025], [1.5, 0.9613], [1.75, 0.9907], [2, 0.9999], [2.0338, 1.0000],
      [2.5, 0.9845], [3, 0.9507], [3.5, 0.9136], [4, 0.8787], [5, 0.8203], [6, 0.7761],
      [8, 0.7162], [11, 0.6644], [15, 0.6267], [22, 0.5935], [35, 0.5670], [60, 0.5484],
      [120, 0.5354]]
  lateral_curve: [[0.25, 0.2459], [0.5, 0.4680], [0.75, 0.6486], [1, 0.7813], [1.25, 0.8711],
      [1.5, 0.9281], [1.75, 0.9626], [2, 0.9825], [2.5, 0.9984], [2.79833, 1.0000],
      [3, 0.9995], [3.5, 0.9952], [4, 0.9893], [5, 0.9774], [6, 0.9672], [8, 0.9525],
      [11, 0.9394], [15, 0.9300], [22, 0.9220], [35, 0.9162], [60, 0.9127], [120, 0.9106]]
signals:                           # physical input -> where it is on the bus
  wheel_speed_fl: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_FL, unit: km/h}
  wheel_speed_fr: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_FR, unit: km/h}
  wheel_speed_rl: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_RL, unit: km/h}
  wheel_speed_rr: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_RR, unit: km/h}
  steering_wheel_angle: {message: STEERING, signal: STEER_ANGLE, unit: deg}
  yaw_rate: {message: IMU, signal: YAW_RATE, unit: deg/s}
  accel_x: {message: IMU, signal: ACCEL_X, unit: m/s^2}
  accel_y: {message: IMU, signal: ACCEL_Y, unit: m/s^2}
  # optional: speed (vehicle speed over ground), road_wheel_angle (instead of
  # steering_wheel_angle), lateral_velocity (required with filter.estimate_lateral_velocity:
  # false). Every entry takes message, signal, and:
  #   unit:      wheel speeds km/h | m/s | mph | rad/s | rpm (wheel angular speed x radius);
  #              speeds km/h | m/s | mph; angles deg | rad; rates deg/s | rad/s;
  #              accelerations m/s^2 | g. Default: the DBC signal's unit, if one of these.
  #   factor:    applied after the unit conversion, default 1; -1 flips a sign convention.
  #   timeout_s: age after which the value is stale, 0.001..10 s; default 3 x the message's
  #              GenMsgCycleTime from the DBC, else 0.1 s.
  # e.g. speed: {message: VEHICLE_SPEED, signal: SPEED, unit: km/h}

filter:                            # the estimator's tuning; every other key as below
  method: ekf                      # by the accuracy benchmark (README); the key: ckf
  model: auto                      # both tyre-model forms, weighed by the near-limit data

# Optional sections; every key has the default shown.
#
# filter:                              # the estimator's tuning (EstimatorSettings)
#                                      # (each key's range: mu_can/limits.py)
#   method: ckf                        # ckf | ukf | ekf
#   model: exact                       # tyre-model form: exact | normalised | auto
#   mu_initial: 0.8                    # mu_min <= mu_initial <= mu_max
#   mu_initial_std: 0.25
#   mu_min: 0.05
#   mu_max: 1.3
#   mu_common_rate_per_s: 0.005        # variance growth of the road's mu, all wheels [1/s]
#   mu_wheel_rate_per_s: 0.002         # variance growth of each wheel's deviation [1/s]
#   estimate_lateral_velocity: true    # false: v_y from signals.lateral_velocity
#   estimate_accel_bias: false         # true: bias states on a_x, a_y
#   accel_bias_initial_std_mps2: 1.0
#   accel_bias_rate_m2ps5: 0.002
#   vy_initial_std_mps: 0.3
#   vy_rate_m2ps3: 0.05
#   accel_noise_mps2: 1.0              # a_x, a_y: sensor noise and tyre-model error
#   yaw_rate_noise_radps: 0.003
#   yaw_rate_offset_time_s: 10.0       # straight running the yaw-rate offset averages over;
#                                      # 0: not learnt
#   accel_x_offset_time_s: 10.0        # straight unbraked running the a_x offset of the v_x
#                                      # integration averages over; 0: not learnt
#   yaw_acceleration_model_error_radps2: 0.6
#   steer_compliance_deg_per_kn: 0.0   # road-wheel angle given way per kN of front force
#   steer_compliance_std_deg_per_kn: 1.2
#   yaw_acceleration_window_s: 0.08    # centred derivative of yaw rate; inputs lag by half
#   min_speed_mps: 3.0
#   wheel_speed_noise_mps: 0.05
#   speed_signal_noise_mps: 0.05
#   speed_process_noise_mps2: 0.3
#   speed_gate_sigma: 4.0
#   braking_reference_share: 0.5       # braking: the fastest wheel's share of its load's part
#                                      # of the deceleration, whose slip corrects v_x; 0: none
#   wheel_radius_std: 0.02             # prior std of each wheel's rolling radius over the
#                                      # wheels' mean, learnt rolling freely; 0: not learnt
#   speed_signal_scale_std: 0.03       # prior std of the speed signal's scale, likewise
#   wheel_calibration_time_s: 20.0     # free rolling that brings those std to a tenth
#   stiffness_rate_per_s: 0.0001       # drift of a learnt longitudinal stiffness [1/s]
#   max_gap_s: 0.5                     # a longer step gap restarts the input window;
#                                      # at least 2 loop periods
#   excitation_std: 0.05               # a wheel is excited when its information would bring
#   excitation_time_s: 1.0             # its std to excitation_std within excitation_time_s
#   divergence_nis_limit: 3.76         # mean NIS over the window beyond which the filter
#   divergence_window_s: 1.0           # restarts from its prior (status FILTER_RESET)
#   plausibility_limit_mps2: 3.0       # mean |a_y - v_x r| beyond which yaw rate and a_y
#   plausibility_window_s: 0.5         # cannot both be right (status INPUTS_IMPLAUSIBLE)
#   form_prior_log_odds: 3.0           # auto: evidence the normalised form needs to lead
#   form_evidence_limit: 20.0          # auto: the most evidence either form can bank
#   ukf_alpha: 1.0
#   ukf_beta: 2.0
#   ukf_kappa: 0.0
#
# e2e:                                 # checks of the AUTOSAR E2E protection of inputs
#   check_crc: true
#   check_counter: true
#   max_delta_counter: 2               # largest accepted alive-counter step, 1..14 frames
#   overrides: {}                      # per message: replaces the DBC's E2E_* attributes, e.g.
#     # STEERING: {profile: P01, data_id: 0x0BC4}
#     # WHEEL_SPEEDS: {profile: P02, data_id_list: "3A1F5C7E92B4D60816284A6C8EA0C2E4"}
#     # VEHICLE_SPEED: {profile: NONE}   # no checks for this message
#
# output:                              # what is broadcast (dbc/mu_can_output.dbc)
#   enabled: true                      # false: listen only, send nothing
#   messages: [MU_ESTIMATE, MU_UNCERTAINTY, MU_STATUS]
