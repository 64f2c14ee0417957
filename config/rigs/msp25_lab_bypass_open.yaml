# MSP25-class rig as a lab has it (docs/rig_sim.md, "Disturbances"): the nominal rig of
# msp25_bypass_open.yaml (bypass throttle OPEN, damper fitted) with the disturbances
# of a real rig on: pump pressure ripple, supply drift, mains pickup, frame resonance. The
# other throttle setting: msp25_lab.yaml. Units SI; every key is listed.
model: msp25
rig_id: msp25-lab-bypass-open

limits:                          # what no drive may exceed (checked before anything is played)
  stroke_m: 0.120                # m, |x| about mid-stroke; <= S/2 - end_stops.margin_m
  velocity_m_s: 2.0              # m/s; <= the no-load velocity of the open valve (3.35 m/s)
  acceleration_m_s2: 0           # m/s^2, 0 = not checked
  force_n: 24000                 # N, rating; <= A (P_s - p_T) = 24.4 kN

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

actuator:                        # double rod
  bore_m: 0.050                  # m
  rod_m: 0.037                   # m -> A = 8.88 cm^2
  stroke_m: 0.25                 # m, S (end stops at +/- S/2)
  dead_volume_m3: 60.0e-6        # m^3 per side -> 171 cm^3 per chamber at mid-stroke
  moving_mass_kg: 12             # kg

oil:
  bulk_modulus_pa: 1.2e9         # Pa, beta_eff (oil 1.4-1.7 GPa, de-rated for hoses and air)
  density_kg_m3: 860             # kg/m^3, rho
  air_fraction: 0                # 1, epsilon of the entrained-air law; 0 = off
  atmospheric_pressure_pa: 101325  # Pa, p_a of the entrained-air law

leakage:
  cross_piston_m3_s_pa: 1.0e-13  # m^3/(s Pa), C_li

bypass:                          # throttle between the chambers
  open: true                     # s_by: true = open
  orifice_diameter_m: 1.6e-3     # m, d_o
  discharge_coefficient: 0.65    # 1, C_d

friction:                        # F_fr = [F_C + (F_S - F_C) exp(-(v/v_S)^2)] tanh(v/v_eps) + b v
  coulomb_n: 40                  # N, F_C
  static_n: 60                   # N, F_S
  stribeck_velocity_m_s: 0.01    # m/s, v_S
  viscous_n_s_m: 200             # N s/m, b
  smoothing_velocity_m_s: 1.0e-3 # m/s, v_eps

damper:                          # twin-tube specimen: digressive, asymmetric, lagged, gas spring
  present: true
  rebound_low_n_s_m: 8000        # N s/m, c_r1
  rebound_high_n_s_m: 1500       # N s/m, c_r2
  rebound_knee_m_s: 0.1          # m/s, v_kr
  compression_low_n_s_m: 3000    # N s/m, c_c1
  compression_high_n_s_m: 1000   # N s/m, c_c2
  compression_knee_m_s: 0.1      # m/s, v_kc
  blend_velocity_m_s: 1.0e-3     # m/s, scale of the rebound/compression blend
  hysteresis_lag_s: 1.0e-3       # s, tau_h
  gas_pressure_pa: 0.5e6         # Pa, p_g0
  gas_rod_m: 0.020               # m, damper rod diameter
  gas_volume_m3: 120.0e-6        # m^3, V_g0
  gas_polytropic_index: 1.2      # 1, n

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
  force:                         # load cell on the crosshead (measures F_h + F_gas)
    range: 25000                 # N, full scale +/-
    bits: 16                     # -> q = 0.76 N
    noise_std: 2.0               # N, sigma
  anti_alias_cutoff_ratio: 0.25  # 1, 4th-order Butterworth cut-off / output_hz (256 Hz)

seed: 1                          # noise seed, mixed with each replay's noise stream

disturbances:                    # a real rig's disturbances (docs/rig_sim.md, "Disturbances"), all on
  supply_ripple:                 # pump pressure ripple into the valve's supply port
    enabled: true
    pistons: 9                   # axial piston pump, 9 pistons
    shaft_speed_rpm: 1450        # rpm, 4-pole induction motor on 50 Hz -> f_p = 217.5 Hz
    fundamental_pa: 1.5e5        # Pa (1.5 bar) at f_p, after the manifold accumulator
    second_harmonic_pa: 0.6e5    # Pa (0.6 bar) at 2 f_p
    third_harmonic_pa: 0.3e5     # Pa (0.3 bar) at 3 f_p
  supply_drift:                  # slow drift of the compensator's set pressure
    enabled: true
    amplitude_pa: 1.0e5          # Pa (1 bar) peak
    period_s: 600                # s, a cooler / thermostat cycle of the power unit
  mains_pickup:                  # hum on both transducer signals, asynchronous to the drive
    enabled: true
    frequency_hz: 50             # Hz, mains
    displacement_m: 2.5e-6       # m peak (0.2 mV on the +/-10 V LVDT signal, under one LSB)
    force_n: 0.5                 # N peak (the same 2e-5 of full scale on the load cell)
  frame:                         # crosshead resonance between specimen and frame
    enabled: true
    mass_kg: 40                  # kg, m_f: crosshead, load cell and upper fixture
    stiffness_n_m: 1.0e8         # N/m, k_f: columns and crosshead (100 kN/mm) -> 252 Hz
    damping_ratio: 0.02          # 1, zeta_f: a bolted steel frame

solver:                          # CVODE BDF / Newton with the analytic Jacobian
  relative_tolerance: 1.0e-4     # 1 (absolute tolerances scale with it, docs/rig_sim.md)
  max_step_s: 0                  # s, 0 = bounded by the controller period only
  max_order: 4                   # 1, CVODE's highest BDF order, 1..5 (docs/rig_sim.md)
  spool_substeps: 1              # 1, cascade: the spool's RK4 substeps per controller period
  libm_functions: false          # true: libm's tanh and pow; false: rig_sim's (docs/rig_sim.md)
  formulation: cascade           # cascade (fast) or monolithic (CVodeReInit every tick)
