# rigloop campaign settings for a road simulator (a rig YAML with model: two_post_halfcar or
# four_poster): the multi-channel campaign's defaults, stated. Every key is optional and every
# key the reader takes is here (services/config/multi_channel_campaign_config.cpp), each with its
# reason in docs/correction.md, "Several channels from the command line". `rigloop campaign
# --rig <road simulator>` reads this file when no --config is given.
# Units: s, Hz, m, percent.
method: ss                    # ss (MIMO subspace model) | ssest (ss refined by PEM) | frf (H1 matrix)
# The drive channels to correct, by the rig's names (front.drive, rear_left.drive, ...); the
# others are held at 0. []: every drive channel of the rig.
drives: []
# The controlled response channels, one per reference column, by the rig's names
# (front.displacement, body.front.acceleration, wheel.rear.acceleration, front.force, ...).
# []: each driven actuator's displacement (front.drive -> front.displacement).
controlled: []
# State-space orders fitted (ss, ssest); the one whose inverse contracts best against the
# measured H1 is inverted. 12 and 16 are what two or four actuators under a vehicle need.
orders: [4, 6, 8, 12, 16]
weighting: moesp              # moesp | cva | n4sid (N4SID's G was 37-120 % off on coupled plants)
coupling: full                # full (pseudo-inverse of G) | diagonal (each drive from its own channel)
noise_seed: 1                 # noise realisation of every replay: noise_seed * 1000 + replay

identification:               # uncorrelated band-limited noise on every drive channel
  excitation: uniform_noise   # uniform_noise only for several channels (prbs, multisine refused)
  duration_s: 30
  level_m: 0.001              # peak, m, per channel
  level_kind: peak            # peak | rms
  band_low_hz: 0
  band_high_hz: 150
  transition_hz: 20
  taper_s: 0.5
  seed: 1                     # channel c uses seed + c * 0x9E3779B97F4A7C15
  spectrum: flat              # flat | pink (equal power per octave above corner_hz: more drive in the ride band)
  corner_hz: 0.5              # pink only: flat below this, Hz
  low_band_hz: 0              # > 0: a second, decimated subspace fit blended in below this (ss, ssest); 0: off
  low_band_decimation: 16     # decimation of that fit; low_band_hz must be below its Nyquist frequency
  low_band_orders: [4, 6, 8, 10]  # orders of the low-band fit; the best blended check is inverted

inverse:
  band_low_hz: 0
  # not the single-channel 160: a drive change above 50-100 Hz moves the road simulators'
  # wheel-hop band more than its own (docs/correction.md, "What the wheel-hop error is")
  band_high_hz: 70
  transition_hz: 30
  regularisation: 1.0e-4      # lambda relative to max over the band of sigma_max(G)^2
  q_high_hz: 0                # 0: band_high_hz + transition_hz
  q_transition_hz: 30
  pad_samples: -1             # -1: max(N / 4, 4096)

frf:                          # the H1 matrix of the identification run
  segment_length: 2048
  overlap: 0.5
  coherence_threshold: 0.8    # bins trusted by the convergence check (and frf's mask)

correction:
  gain: 1.0
  tolerance_percent: 0.2      # converged when every controlled channel's e_rel <= this
  stall_threshold: 0.02
  max_iterations: 10
  max_consecutive_rollbacks: 2
  gain_reduction: 0.5
  initial_drive: inverse      # inverse (u_0 = Q[L r]) | reference (u_0 = r; needs n_d = n_r)
  # true: u_0 = Q[r + L (r - G r)], for controlled channels that are the drives' own
  # displacements (n_d = n_r).
  initial_around_reference: false
  evaluation_begin_s: -1      # < 0: everything but the taper at each end
  evaluation_end_s: -1
  safety:                     # applied to every drive channel against its own actuator's limits
    taper_s: 1.0
    margin: 0.02
    policy: clip              # clip | scale | refuse
  # linear: every correction from the identified model's inverse (and the learned G);
  # nonlinear: every drive solved on the lab's vehicle model, fitted to the identification run
  # first (docs/correction.md, "The nonlinear model of the rig as a campaign setting")
  model: linear
  vehicle_model:
    file: ""                  # a road-simulator rig YAML (its structure and starting parameters)
    fit_linearisations: 10    # Levenberg-Marquardt linearisations of the fit; 0: not fitted
    fit_duration_s: 0         # the first seconds of the identification run fitted; 0: all
    fit_threads: 1            # the Jacobian's columns simulated on this many threads
    inner_iterations: 8       # corrections on the model per drive (each one simulation)
    # replays: after every replay the model fitted again (from its current factors) on the
    # identification run and the replays so far; none: the identification run's fit throughout
    refit: none
    refit_linearisations: 2   # linearisations of each refit
  learning:                   # G learned from the replays' steps (docs/correction.md, "Learning G from the replays")
    mode: least_squares       # least_squares (pooled posterior, the model as prior) | broyden | none
    forgetting: 0.3           # least_squares: weight of a pair one replay older
    smoothing_bins: 4         # the 2 h + 1 neighbouring bins pooled per estimate
    prior_std: 0.5            # the model's relative uncertainty per entry
    # uniform (prior_std on every bin) | measured (per bin the model's distance from the H1 where
    # it is coherent, at least prior_std_min; prior_std elsewhere)
    prior: uniform
    prior_std_min: 0.1
    # transducer (S_nn above the inverse's stop frequency) | residual (least_squares: also what
    # the pooled fit leaves unexplained, per bin and channel)
    noise: transducer
    step_gain: 0.7            # gamma x this for a correction from a learned G
    # gamma x step_gain_low for such a correction below step_gain_low_hz (2 Hz raised cosine
    # above it; 0: off): the ride band, where the learned G is right, contracts faster at 1
    step_gain_low: 1.0
    step_gain_low_hz: 5
    # x step_gain_high for every learned correction above step_gain_high_hz (10 Hz raised
    # cosine above it; 0: off): with inverse.band_high_hz 160 and x 0.3 above 70 Hz the
    # four-poster ends at 1.73 % instead of 2.14, the two-post body at 1.84 instead of 1.80
    # (docs/correction.md, "What of the error repeats, per band"); four_poster_remote.yaml
    # takes the four-poster to 1.60 % with the 250 Hz band and the identification to 270 Hz
    step_gain_high: 1.0
    step_gain_high_hz: 0
    # iteration 0's replay as a step from rest, learned before the first correction: none |
    # always | auto (when iteration 0's worst e_rel exceeds origin_error_limit_percent)
    origin: auto
    origin_step_gain: 1.0     # gamma x this for the first correction, learned from that pair alone
    origin_error_limit_percent: 20
