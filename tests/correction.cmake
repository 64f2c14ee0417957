# correction: unit tests on fake plants (tests/correction/fake_plant.hpp).
# Eight of its sources compile as one (rigloop_unity_source); the other four define names of theirs
# (kFs, BandNoise, kN, Window) in their anonymous namespaces too and compile on their own.
rigloop_unity_source(correction_test_group
  correction/spectral_inverse_test.cpp
  correction/session_test.cpp
  correction/measured_step_test.cpp
  correction/safety_test.cpp
  correction/signals_test.cpp
  correction/option_fields_test.cpp
  correction/fatigue_test.cpp
  correction/psd_test.cpp)
rigloop_add_unit_test(correction_test
  SOURCES
    ${correction_test_group}
    correction/trajectory_learning_test.cpp
    correction/frame_learning_test.cpp
    correction/nonlinear_model_test.cpp
    correction/change_branch_test.cpp
  DEPS rigloop_correction
  LABELS unit
  TIMEOUT 120)

# Campaign acceptance on the simulated MSP25 rig (slow: CVODE replays of a 60 s reference).
rigloop_add_unit_test(campaign_convergence_test
  SOURCES campaign/campaign_convergence_test.cpp
  DEPS rigloop_services
  LABELS slow
  TIMEOUT 1500
  PROGRAM slow_campaign_tests)

# Issue 15's acceptance on the three bundled rigs, unseen references, a sweep, a model from another
# rig (slow: 18 campaigns of 40 s; 8.5 min on the 2 shared cores under load).
rigloop_add_unit_test(campaign_learning_test
  SOURCES campaign/campaign_learning_test.cpp
  DEPS rigloop_services
  LABELS slow
  TIMEOUT 1500
  PROGRAM slow_campaign_tests)

# Reference CSV files and the CLI's bad-input contract (runs the rigloop executable).
rigloop_add_unit_test(reference_csv_test
  SOURCES campaign/reference_csv_test.cpp
  DEPS rigloop_services
  LABELS unit
  TIMEOUT 120
  PROGRAM rig_sim_unit_tests)
add_dependencies(reference_csv_test rigloop)

# RPC III references, drive files and `rigloop convert` (runs the rigloop executable; one
# in-process campaign pair on the bundled reference).
rigloop_add_unit_test(rpc3_reference_test
  SOURCES campaign/rpc3_reference_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 900
  PROGRAM campaign_medium_tests)
add_dependencies(rpc3_reference_test rigloop)

# The campaign's step progress (a line per step, or a live line on a terminal).
rigloop_add_unit_test(step_progress_test
  SOURCES campaign/step_progress_test.cpp
  DEPS rigloop_services
  LABELS unit
  TIMEOUT 30
  PROGRAM services_fast_tests)

# The seed paper's Tables 2 and 3 on the plain and the lab rigs (docs/paper_reproduction.md):
# prints the table; checks every fit and the BJ noise model's peak at the pump frequency.
rigloop_add_unit_test(paper_tables_test
  SOURCES paper_tables_test.cpp
  DEPS rigloop_services
  LABELS paper
  TIMEOUT 600)

# The campaign on the lab rigs (disturbances on): converges, and ends within 1.5x the floor the
# non-repeating disturbance implies (docs/correction.md, "Noise floor").
rigloop_add_unit_test(disturbed_rig_test
  SOURCES campaign/disturbed_rig_test.cpp
  DEPS rigloop_services
  LABELS slow
  TIMEOUT 1500)

# Multi-channel identification, inverse and correction on coupled linear fake plants
# (tests/support/fake_multi_channel_plant.hpp; docs/correction.md, "Several channels").
rigloop_add_unit_test(multi_channel_correction_test
  SOURCES
    correction/multi_channel_frf_test.cpp
    correction/multi_channel_inverse_test.cpp
    correction/multi_channel_learning_test.cpp
    correction/multi_channel_session_test.cpp
  DEPS rigloop_correction
  LABELS unit
  TIMEOUT 300)

# The in-process multi-channel campaign on coupled linear fake rigs (tests/support/
# fake_multi_channel_rig.hpp): a few seconds.
rigloop_add_unit_test(multi_channel_campaign_test
  SOURCES campaign/multi_channel_campaign_test.cpp
  DEPS rigloop_services
  LABELS unit
  TIMEOUT 300
  PROGRAM services_unit_tests)

# The multi-channel campaign as its 1 x 1 case on the simulated MSP25 against the single-channel
# campaign (slow: CVODE replays of the 60 s reference, three campaigns).
rigloop_add_unit_test(multi_channel_msp25_test
  SOURCES campaign/multi_channel_msp25_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 900
  PROGRAM campaign_medium_tests)

# Issue 16 on the CVODE two-post and four-poster road simulators: remote body accelerations and
# actuator displacements controlled, the diagonal inverse against the full one, the coupling of G
# per band (slow: every replay integrates the whole rig; the four-poster campaign alone took 351 s
# with another campaign beside it on the 2 shared cores).
rigloop_add_unit_test(multi_axis_campaign_test
  SOURCES campaign/multi_axis_campaign_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 1500
  PROGRAM campaign_long_tests_1)

# correction.model nonlinear on the two-post road simulator: the remote body accelerations
# within 1 % on a vehicle model fitted to the identification run, the same model unfitted, its
# refusals, drive safety with grossly wrong models, resume bit for bit, the command's refusal of
# a bad model file (slow: the fit and every inner solve simulate the rig).
rigloop_add_unit_test(vehicle_model_campaign_test
  SOURCES campaign/vehicle_model_campaign_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 1500)
add_dependencies(vehicle_model_campaign_test rigloop)

# Issue 16's diagonal comparison on the two-post with the seat rails controlled (a comfort test's
# channels, strongly coupled): the coupling per band there, the full route within 1 % against
# the diagonal inverse (slow: campaigns, a vehicle model's fit and inner solves on the rig).
rigloop_add_unit_test(comfort_campaign_test
  SOURCES campaign/comfort_campaign_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 1500)

# correction.model nonlinear on the four-poster: the four body-corner accelerations within 1 %
# on a hand-made wrong vehicle model fitted to the identification run, on two references (slow:
# the fit and every inner solve simulate the full car; 101 and 84 s CPU).
rigloop_add_unit_test(vehicle_model_four_poster_test
  SOURCES campaign/vehicle_model_four_poster_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 1500)

# What a correction step above 20 Hz does to the two-post's 5-20 Hz body accelerations, and the
# bound of compensating it (slow: CVODE replays and five resumed campaigns).
rigloop_add_unit_test(multi_axis_cross_frequency_test
  SOURCES campaign/multi_axis_cross_frequency_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 1500
  PROGRAM campaign_long_tests_1)

# What of the road simulators' final error repeats, per band, and how well the learned G and the
# dampers' law predict a correction's effect (slow: two campaigns and a dozen CVODE replays).
rigloop_add_unit_test(multi_axis_error_split_test
  SOURCES campaign/multi_axis_error_split_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 1500
  PROGRAM campaign_long_tests_2)
