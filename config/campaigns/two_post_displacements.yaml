# rigloop campaign settings for controlling the actuators' own displacements on a road simulator
# (`rigloop campaign --rig config/rigs/two_post_halfcar.yaml --config
# config/campaigns/two_post_displacements.yaml --reference REF.csv`, REF with the columns
# front.displacement and rear.displacement). Only the keys that differ from
# multi_axis_default.yaml are given; every other key takes that file's default. Measured on the
# two-post (docs/correction.md, "Several channels on the road simulators" and "What of the error
# repeats, per band"; tests/campaign/multi_axis_campaign_test TwoPostActuatorDisplacements):
# 0.179 % and 0.199 % (reference seeds 47 and 61) after 3 corrections, against 0.183 / 0.207 %
# with the excitation to 40 Hz and 4 bins per learned estimate, and 1.20 % with the remote
# accelerations' defaults (ss orders 4-16, 0-150 Hz, 30 s) without learning.
# Units: s, Hz.
method: frf                   # the H1 table, masked by the multiple coherence
controlled: [front.displacement, rear.displacement]

identification:
  duration_s: 60
  band_high_hz: 50            # 20 Hz roll-off above (transition_hz, the default)

correction:
  learning:
    smoothing_bins: 8         # 2 h + 1 = 17 neighbouring bins pooled per estimate
