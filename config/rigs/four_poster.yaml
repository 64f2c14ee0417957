# Four-poster road simulator under a full vehicle (a passenger car: four corners, body heave,
# pitch and roll, a front anti-roll bar). Parameters and their reasoning: docs/rig_sim.md, "Multi-axis rigs".
# Every wheel pad sits on one servo-hydraulic actuator, the MSP25's model (docs/rig_model.md)
# without the specimen: its sections below have the MSP25's keys. Units SI throughout (the key
# names carry them). Loaded by services/config/road_rig_config.cpp; every key is listed here, an
# unknown key or an out-of-range value is an error naming the key.
model: four_poster
rig_id: four-poster-sim

limits:                          # what no drive may exceed (checked before anything is played)
  stroke_m: 0.120                # m, |x| about mid-stroke; <= S/2 - end_stops.margin_m
  velocity_m_s: 2.0              # m/s; <= the no-load velocity of the open valve (3.35 m/s)
  acceleration_m_s2: 0           # m/s^2, 0 = not checked
  force_n: 24000                 # N, rating; <= A (P_s - p_T) = 24.4 kN; >= 2x a corner's static load

rates:
  controller_hz: 4096            # Hz, f_c; an integer multiple of output_hz
  output_hz: 1024                # Hz, drive and response sample rate

supply:
  supply_pressure_pa: 28.0e6     # Pa, P_s
  return_pressure_pa: 0.5e6      # Pa, p_T

valve:                           # three-stage servo-valve, spool normalised to +/-1
  rated_flow_m3_s: 1.5e-3        # m^3/s, Q_N = 90 l/min
  rated_pressure_drop_pa: 7.0e6  # Pa, total over both lands (3.5 MPa per land) -> K_v = 8.02e-7
  natural_frequency_hz: 150      # Hz, omega_v / 2 pi
  damping_ratio: 0.7             # 1, zeta_v
  rate_limit_per_s: 600          # 1/s, r_max (spool travel per second)
  underlap: 0.005                # 1, x_u (null leakage about 1.8 l/min)
  transition_pressure_pa: 1.0e5  # Pa, p_tr of the regularised square root

actuator:                        # double rod, +/-125 mm (a road simulator's wheel-pad actuator)
  bore_m: 0.050                  # m
  rod_m: 0.037                   # m -> A = 8.88 cm^2
  stroke_m: 0.25                 # m, S (end stops at +/- S/2)
  dead_volume_m3: 60.0e-6        # m^3 per side -> 171 cm^3 per chamber at mid-stroke
  moving_mass_kg: 30             # kg: piston and rod 12 kg, wheel pad 18 kg

oil:
  bulk_modulus_pa: 1.2e9         # Pa, beta_eff (oil 1.4-1.7 GPa, de-rated for hoses and air)
  density_kg_m3: 860             # kg/m^3, rho
  air_fraction: 0                # 1, epsilon of the entrained-air law; 0 = off
  atmospheric_pressure_pa: 101325  # Pa, p_a of the entrained-air law

leakage:
  cross_piston_m3_s_pa: 1.0e-13  # m^3/(s Pa), C_li

bypass:                          # throttle between the chambers
  open: false                    # s_by: false = closed
  orifice_diameter_m: 1.6e-3     # m, d_o
  discharge_coefficient: 0.65    # 1, C_d

friction:                        # F_fr = [F_C + (F_S - F_C) exp(-(v/v_S)^2)] tanh(v/v_eps) + b v
  coulomb_n: 40                  # N, F_C
  static_n: 60                   # N, F_S
  stribeck_velocity_m_s: 0.01    # m/s, v_S
  viscous_n_s_m: 200             # N s/m, b
  smoothing_velocity_m_s: 1.0e-3 # m/s, v_eps

end_stops:
  stiffness_n_m: 2.0e7           # N/m, k_es
  damping_n_s_m: 2.0e4           # N s/m, c_es
  margin_m: 0.005                # m, kept free between limits.stroke_m and each end stop

gravity_m_s2: 9.81               # m/s^2

controller:                      # discrete PID + high-pass feed-forward, zero-order hold
  proportional_per_m: 17.9       # 1/m, K_p (2.24 V/V)
  integral_per_m_s: 56           # 1/(m s), K_i
  derivative_s_per_m: 0          # s/m, K_d
  derivative_filter_hz: 500      # Hz, cut-off of the derivative filter
  feedforward_gain_per_m: 375    # 1/m, G_ff = omega_hp / K_qv (about 0.9x overshoots less)
  feedforward_highpass_hz: 200   # Hz, f_hp

transducers:
  displacement:                  # LVDT
    range: 0.125                 # m, full scale +/-
    bits: 16                     # -> q = 3.8 um
    noise_std: 2.0e-6            # m, sigma
  force:                         # load cell under the wheel pad's top plate (the tyre contact force)
    range: 25000                 # N, full scale +/-
    bits: 16                     # -> q = 0.76 N
    noise_std: 2.0               # N, sigma
  anti_alias_cutoff_ratio: 0.25  # 1, 4th-order Butterworth cut-off / output_hz (256 Hz)

seed: 1                          # noise seed, mixed with each replay's noise stream

solver:                          # CVODE BDF / Newton with the analytic Jacobian (cascade: the
                                 # spools per controller period, everything else in CVODE)
  relative_tolerance: 1.0e-4     # 1 (absolute tolerances scale with it, docs/rig_sim.md)
  max_step_s: 0                  # s, 0 = bounded by the controller period only

body:                            # the sprung mass (rigid), positions from its centre of gravity
  sprung_mass_kg: 1400           # kg, m_s (a 1560 kg car less 4 wheels of 37-40 kg)
  pitch_inertia_kg_m2: 2100      # kg m^2, I_y (radius of gyration 1.22 m = 0.45 wheelbase)
  roll_inertia_kg_m2: 500        # kg m^2, I_x (radius of gyration 0.60 m)
  cg_to_front_axle_m: 1.15       # m, a (wheelbase 2.70 m, 57 % of the weight on the front)
  cg_to_rear_axle_m: 1.55        # m, b

front:                           # per wheel of the front axle
  unsprung_mass_kg: 40           # kg, m_u: wheel, tyre, hub, brake, half the links
  spring_n_m: 26000              # N/m, k_s: the coil spring's wheel rate
  tyre_stiffness_n_m: 230000     # N/m, k_t: a 205/55 R16 at 2.3 bar
  tyre_damping_n_s_m: 100        # N s/m, c_t: a tyre's small damping
  anti_roll_bar_n_m: 10000       # N/m, k_arb: F = k_arb (d_left - d_right) at each wheel
  track_m: 1.55                  # m, wheel to wheel
  damper:                        # the MSP25 specimen's law at the wheel: digressive, asymmetric
    rebound_low_n_s_m: 3000      # N s/m, c_r1
    rebound_high_n_s_m: 1200     # N s/m, c_r2
    rebound_knee_m_s: 0.12       # m/s, v_kr
    compression_low_n_s_m: 1300  # N s/m, c_c1
    compression_high_n_s_m: 500  # N s/m, c_c2
    compression_knee_m_s: 0.12   # m/s, v_kc
    blend_velocity_m_s: 1.0e-3   # m/s, scale of the rebound/compression blend

rear:                            # per wheel of the rear axle
  unsprung_mass_kg: 37           # kg, m_u: wheel, tyre, hub, brake, half the links
  spring_n_m: 24000              # N/m, k_s: the coil spring's wheel rate
  tyre_stiffness_n_m: 230000     # N/m, k_t: a 205/55 R16 at 2.3 bar
  tyre_damping_n_s_m: 100        # N s/m, c_t: a tyre's small damping
  anti_roll_bar_n_m: 0           # N/m, k_arb: F = k_arb (d_left - d_right) at each wheel
  track_m: 1.55                  # m, wheel to wheel
  damper:                        # the MSP25 specimen's law at the wheel: digressive, asymmetric
    rebound_low_n_s_m: 2600      # N s/m, c_r1
    rebound_high_n_s_m: 1000     # N s/m, c_r2
    rebound_knee_m_s: 0.12       # m/s, v_kr
    compression_low_n_s_m: 1100  # N s/m, c_c1
    compression_high_n_s_m: 450  # N s/m, c_c2
    compression_knee_m_s: 0.12   # m/s, v_kc
    blend_velocity_m_s: 1.0e-3   # m/s, scale of the rebound/compression blend

accelerometers:                  # vertical accelerations from rest (gravity not in them)
  body:                          # on the body over each corner
    range: 50                    # m/s^2, full scale +/- (5 g)
    bits: 16                     # -> q = 1.5 mm/s^2
    noise_std: 2.0e-3            # m/s^2, sigma (0.2 mg)
  wheel:                         # on each wheel carrier (unsprung mass)
    range: 500                   # m/s^2, full scale +/- (50 g)
    bits: 16                     # -> q = 15 mm/s^2
    noise_std: 2.0e-2            # m/s^2, sigma
  body_points:                   # more body accelerometers (accelerometers.body's transducer):
                                 # a comfort test's seat rails, under each seat's hip point,
                                 # channels body.<name>.acceleration after the corners'
    - name: driver_seat          # the driver's seat rail (left-hand drive)
      x_m: -0.20                 # m from the CG: 1.35 m behind the front axle (1.30-1.45 m)
      y_m: 0.37                  # m, left of the centre line (seat centre 0.35-0.40 m)
    - name: rear_seat            # the rear right passenger's seat rail
      x_m: -1.05                 # m: 0.85 m behind the driver's (couple distance 0.80-0.90 m)
      y_m: -0.37                 # m, right of the centre line
