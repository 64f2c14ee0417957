# rigloop campaign settings: the defaults, stated. Every key is optional and every key the reader
# takes is here (services/config/campaign_config.cpp; correction.*: correction/option_fields.hpp),
# each with its reason in docs/correction.md, "Settings".
# Units: s, Hz, m, percent.
method: parametric            # parametric (inverse of the identified model) | frf (H1 baseline)
# Candidate structures (rigloop identify specs): the seed paper's experimental set, plus ssest:4.
# The campaign inverts the one with the best validation simulation fit. Quote each spec: YAML
# would split an unquoted arx:4,3,1 at its commas.
candidates: ["arx:4,3,1", "arx:10,6,1", "oe:3,4,1", "bj:3,3,4,4,1", "armax:4,4,4,1", "ssest:4"]
noise_seed: 1                 # noise realisation of every replay: noise_seed * 1000 + replay
# rms of the displacement measurement's noise + quantisation, m, for the noise floor: 0 takes the
# rig's own (the simulator knows it from the rig YAML); set it for a controller bridge.
measurement_noise_rms_m: 0
# Fit the chosen structure again after every accepted iteration (identification run + (u_k, y_k))
# and rebuild the inverse: better at iteration 1 (0.29 % vs 0.45 %), not at 3, so off.
update_model: false

identification:
  excitation: uniform_noise   # uniform_noise (as the paper) | prbs | multisine
  duration_s: 30
  # 1 mm peak keeps the run's velocity well inside the limits: a larger level gets scaled by the
  # safety check to the velocity limit anyway and then saturates the valve (a nonlinear, poorer
  # model: validation fit 86 % at 4 mm vs 89 % at 1 mm on msp25_bypass_closed).
  level_m: 0.001              # peak, m
  level_kind: peak            # peak | rms
  band_low_hz: 0
  band_high_hz: 150           # 200 spreads the same peak level thinner: 88 % fit, 0.2 % at iteration 4
  transition_hz: 20
  taper_s: 0.5
  seed: 1                     # the excitation's realisation
  prbs_order: 0               # prbs only: 0 = the smallest order whose period covers the run
  prbs_clock_divider: 0       # prbs only: 0 = max(1, floor(0.4 fs / band_high_hz))
  # Where the model the corrections invert is identified: rest (the run above alone) |
  # superposed (after iteration 0, one replay of u_0 + e, e this excitation at trajectory_level_m
  # on the reference's length; the structure chosen above is fitted to (e, y(u_0 + e) - y(u_0)),
  # the rig's incremental dynamics along this very trajectory). superposed: iteration 1 at
  # 0.28-0.35 % instead of 0.42-0.86 %, so that the learned iteration 2 reaches 0.10-0.11 % on
  # every rig (docs/correction.md, "Two corrections"); it costs one replay. auto (the default):
  # superposed when the reference's content stays put along the record (its content drift, the
  # ratio of the highest to the lowest mean frequency of its four quarters, <= trajectory_drift_limit:
  # roads 1.1-2.3) and the nonlinear model does not make the first correction, else rest (a
  # 1-100 Hz sweep, drift 27: iteration 2 at 0.66-0.79 % instead of 0.66-1.20 %, one replay
  # fewer; docs/correction.md, "The sweep: which model to invert"; a road with
  # correction.nonlinear.use steady, the default: the model fitted to iteration 0 takes this
  # replay's place, "One replay fewer on a road"); superposed whatever the reference with
  # --model (this rig's only identification). pair: rest,
  # plus the same replay learned from as a secant pair (a measurement: no better on the sweep,
  # docs/correction.md, "Time frames").
  trajectory: auto
  trajectory_level_m: 0.0005  # peak of e, m
  trajectory_drift_limit: 4   # auto: superposed up to this content drift
  estimation_fraction: 0.7    # first 70 % estimates, the rest validates
  detrend: mean               # none | mean | linear

inverse:                      # L = B conj(G) / (|G|^2 + lambda), Q a zero-phase low-pass
  band_low_hz: 0              # keep DC
  band_high_hz: 160           # the road's content (< 35 Hz) and its harmonics; 60 Hz leaves a
                              # 0.1 % floor of uncorrected harmonics above 90 Hz on the MSP25
  transition_hz: 30
  regularisation: 1.0e-4      # lambda relative to max |G|^2 over the band
  q_high_hz: 0                # Q passes up to here; 0 = band_high_hz + transition_hz
  q_transition_hz: 30         # Q's roll-off
  pad_samples: -1             # zero padding of the FFT filtering; -1 = max(N / 4, 4096)
  # The band that follows the error (docs/correction.md, "The band that follows the error"): after
  # iteration 0, where r - y_0 lies above ratio x white noise's share beyond band_high_hz (bands
  # of band_width_hz, up to max_hz: a sweep's harmonics), one replay of u_0 + an excitation of
  # that added band at level_m peak is learned from as a secant pair and the band is widened to
  # it. none | drifting (only on a reference whose content drift exceeds
  # identification.trajectory_drift_limit: a sweep, never a road) | always.
  harmonics:
    use: drifting
    ratio: 2                  # error rms / the noise's share per band
    band_width_hz: 10
    max_hz: 400               # the band reaches at most here (Q stops 60 Hz above)
    level_m: 0.00025          # peak of the added band's excitation, m
    from_hz: 0                # its lower edge; 0 = inverse.band_high_hz (the added band alone)

correction:
  gain: 1.0                   # gamma
  tolerance_percent: 0.2      # converged when e_rel <= this
  max_iterations: 10
  initial_drive: inverse      # inverse (u0 = L r in band) | reference (u0 = r)
  evaluation_begin_s: -1      # e_rel over [begin, end] s; -1 = all but the taper at each end
  evaluation_end_s: -1
  safety:
    taper_s: 1.0              # cosine ramp-in/out of every drive
    margin: 0.02              # drives stay within 98 % of the rig limits
    # clip (changes only the samples beyond a limit) | scale (the whole drive) | refuse. Near the
    # stroke limit scale stalls: 0.145 % where clip reaches 0.012 % (docs/correction.md).
    policy: clip
  stall_threshold: 0.02       # stalled when e_rel improves by less than 2 % (relative)
  max_consecutive_rollbacks: 2  # not better twice in a row: the end (diverged, or at_floor / stalled within the scatter)
  gain_reduction: 0.5         # gamma halves on every iteration that is not better
  scatter_band: 1.4142135623730951  # replay scatter band / non-repeating floor: sqrt(2), the most two replays of one drive differ by (rms)
  floor_replays: 2            # replays of the best drive that measure the floor before a streak within the scatter ends
  learning:                   # the rig's response along the trajectory, learnt from the replays
    mode: secant              # secant | none (the identified model's inverse throughout)
    forgetting: 0.3           # weight of a pair one replay older than the newest
    smoothing_bins: 8         # 2 h + 1 bins per estimate
    prior_std: 0.5            # the model's relative uncertainty
    # gamma x this for every correction computed from a learned response: the rig's response to
    # a learned (smaller) step is 1.3-1.8x what the step it learned from saw, so a full step
    # overshoots. 0.7 (with identification.trajectory superposed): 0.10-0.11 % at iteration 2
    # where 1 gave 0.19-0.22 % (docs/correction.md, "Two corrections").
    step_gain: 0.7
    # Iteration 0's replay as a secant through the origin (u = 0, y = 0), learned before the
    # first correction: none | drifting (when the reference's content drift exceeds
    # origin_drift_limit: a sweep, where each bin belongs to one time window, so Y_0 / U_0 is the
    # rig's describing function there) | always. drifting: the sweep's iterations 1 and 2 at
    # 1.21-1.48 % and 0.52-0.67 % instead of 1.65-2.45 % and 0.66-0.79 %; on a road it made
    # iteration 2 worse (0.170-0.195 % instead of 0.105-0.109 %, closed and no specimen), so roads
    # keep the model around the trajectory alone (docs/correction.md, "The first correction from
    # iteration 0").
    origin: drifting
    origin_drift_limit: 4     # the content drift (as identification.trajectory_drift_limit)
    origin_step_gain: 1.0     # gamma x this for the correction learned from the origin pair: 0.7 left 3.1-3.5 % at iteration 1
    # The secant per time frame (Hann frames of frame_s, 50 % overlap) instead of per bin of the
    # whole record: none | drifting (content drift above origin_drift_limit: a sweep, whose
    # harmonics at time t fall into record-long bins of later times) | always
    # (docs/correction.md, "Time frames").
    frames: none
    frame_s: 2.0              # the frame length, s
    frame_smoothing_bins: 2   # 2 h + 1 of the frame's bins (fs / M_f apart) per estimate
    frame_floor: 0.01         # a frame's bins with less change power than this x its largest keep the prior
    # The gain of a learned correction per time window, measured from the last learned step (how
    # much more the rig responded to it than the learned response says) instead of step_gain:
    # none | drifting (content drift above origin_drift_limit: a sweep) | steady | always
    # (docs/correction.md, "A step gain measured per time window").
    measured_step: drifting
    measured_step_target: 0.7 # the share of the error a measured step is meant to remove
    measured_window_s: 1.0    # the windows' length, s
  nonlinear:                  # corrections from a nonlinear model of the rig fitted to every replay
    # (LTI model + a branch of the response's velocity: tanh, |v| v, linear terms), iterated on
    # before the rig plays: none | drifting (content drift above learning.origin_drift_limit) |
    # steady (at most that: a road) | always (docs/correction.md, "Iterating on a nonlinear
    # model"). steady with corrections 1: on a road the model fitted to iteration 0 makes the
    # first correction in place of the replay around the trajectory (identification.trajectory
    # auto), one replay fewer to 0.2 % on every rig (docs/correction.md, "One replay fewer on a
    # road"); the sweep (drift 27) keeps the learning alone. Not with method frf or update_model.
    use: steady
    taps: 4                   # P: 2 P + 1 shifts per regressor and branch
    velocity_1_m_s: 0.002     # v_1 of tanh(v / v_1): above the velocity noise (0.75 mm/s rms on the MSP25)
    velocity_2_m_s: 0.02      # v_2 of tanh(v / v_2)
    iterations: 10            # model iterations per correction
    step_gain: 1.0            # gamma x this for a correction from the nonlinear model
    ridge: 0.03               # the fit's ridge, relative to the normal equations' diagonal
    linear: model             # the iterations' linear part and preconditioner: model | learned
    corrections: 1            # the first this many corrections from the model, then the learning's; 0: all
  change:                     # the corrections after the first from a branch of the measured response
    # (smooth signs of its velocity, hinges at two knee velocities each way, max(v, 0), |v| v,
    # linear terms, each through a FIR) fitted on the change between the last replay and
    # the best one: none | drifting (content drift above learning.origin_drift_limit: a sweep) |
    # steady | always (docs/correction.md, "The second step from a branch fitted on the change").
    use: drifting
    taps_before: 4            # FIR taps before each sample (the velocity's zero-phase filter)
    taps_after: 64            # FIR taps after it (the closed loop's force-to-displacement response)
    velocity_1_m_s: 0.002     # v_1 of tanh(v / v_1)
    velocity_2_m_s: 0.02      # v_2 of tanh(v / v_2)
    knee_1_m_s: 0.05          # k_1 of the hinges max(v - k_1, 0), max(-v - k_1, 0)
    knee_2_m_s: 0.2           # k_2 of max(v - k_2, 0), max(-v - k_2, 0)
    ridge: 0.03               # the fit's ridge, relative to the normal equations' diagonal
    step_gain: 1.0            # gamma x this for a correction from the branch
    corrections: 0            # corrections 2 .. 1 + this from the branch, then the learning's; 0: all

frf:                          # H1 (Welch) of the identification run: the frf method's model and
  segment_length: 2048        # the convergence check |Q (1 - gamma L G)| < 1 of both methods
  overlap: 0.5
  coherence_threshold: 0.8    # the frf inverse only knows bins with coherence >= this
