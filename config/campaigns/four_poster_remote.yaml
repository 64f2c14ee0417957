# rigloop campaign settings for the four-poster's four body-corner accelerations
# (`rigloop campaign --rig config/rigs/four_poster.yaml --config
# config/campaigns/four_poster_remote.yaml --reference REF.csv`, REF with the four columns below).
# Only the keys that differ from multi_axis_default.yaml are given; every other key takes that
# file's default. The inverse's band reaches the references' content above 100 Hz (it repeats:
# 1.1-1.3 % of the 70 Hz band's 2.14 % is there), with small learned steps above 70 Hz (a step's
# high part moves the wheel-hop band through the dampers), and the identification noise reaches
# the band's edge, so the model is measured where it is inverted. Measured on the four-poster
# (docs/correction.md, "The four-poster above 100 Hz"; tests/campaign/multi_axis_campaign_test
# FourPosterRemoteBodyAccelerations): 1.600 % and 1.507 % (reference seeds 53 and 67) after 8
# corrections, against 2.139 / 1.930 % with multi_axis_default.yaml and 1.731 / 1.618 % with the
# same band and gain but the identification to 150 Hz. Not for the two-post: the identification
# to 190 Hz alone takes its body accelerations from 1.797 to 1.857 % (seed 43).
# Units: s, Hz.
controlled: [body.front_left.acceleration, body.front_right.acceleration,
             body.rear_left.acceleration, body.rear_right.acceleration]

identification:
  band_high_hz: 270           # 20 Hz roll-off above (transition_hz, the default)

inverse:
  band_high_hz: 250           # 30 Hz roll-offs: L zero from 280 Hz, Q from 310 Hz

correction:
  learning:
    step_gain_high: 0.3       # gamma x step_gain x 0.3 for every learned correction ...
    step_gain_high_hz: 70     # ... above 70 Hz (a 10 Hz raised cosine above it)
