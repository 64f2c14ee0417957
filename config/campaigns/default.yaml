# rigloop campaign settings: the defaults, stated. Every key is optional; see
# services/config/campaign_config.cpp for the full list. Units: s, Hz, m, percent.
method: parametric            # parametric (inverse of the identified model) | frf (H1 baseline)
# Candidate structures (rigloop identify specs): the seed paper's experimental set, plus ssest:4.
# The campaign inverts the one with the best validation simulation fit. Quote each spec: YAML
# would split an unquoted arx:4,3,1 at its commas.
candidates: ["arx:4,3,1", "arx:10,6,1", "oe:3,4,1", "bj:3,3,4,4,1", "armax:4,4,4,1", "ssest:4"]
noise_seed: 1                 # noise realisation of every replay: noise_seed * 1000 + replay

identification:
  excitation: uniform_noise   # uniform_noise (as the paper) | prbs | multisine
  duration_s: 30
  level_m: 0.004              # peak, m
  band_low_hz: 0
  band_high_hz: 150
  transition_hz: 20
  taper_s: 0.5
  estimation_fraction: 0.7    # first 70 % estimates, the rest validates
  detrend: mean               # none | mean | linear

correction:
  gain: 1.0                   # gamma
  tolerance_percent: 0.2      # converged when e_rel <= this
  max_iterations: 10
  initial_drive: inverse      # inverse (u0 = L r in band) | reference (u0 = r)
  safety:
    taper_s: 1.0              # cosine ramp-in/out of every drive
    margin: 0.02              # drives stay within 98 % of the rig limits
    policy: scale             # scale | clip | refuse
