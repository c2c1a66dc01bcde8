# Multi-process DDS tests (label "system"): real processes, a domain per run.
set(out_dir ${CMAKE_BINARY_DIR}/system_test_output)

add_test(NAME system_hover_demo
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hover_demo_test.sh $<TARGET_FILE:harrier_launch>
                 ${PROJECT_SOURCE_DIR}/deploy/scenarios/demo/launch.pbtxt ${out_dir})
add_test(NAME system_process_death
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/process_death_test.sh $<TARGET_FILE:harrier_launch>
                 ${PROJECT_SOURCE_DIR}/deploy/scenarios/demo/launch.pbtxt ${out_dir})
add_test(NAME system_bad_config_refused
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bad_config_test.sh $<TARGET_FILE_DIR:io_bridge>
                 ${PROJECT_SOURCE_DIR}/tests/data)
set_tests_properties(system_hover_demo system_process_death PROPERTIES
                     LABELS system TIMEOUT 180 RUN_SERIAL TRUE)
set_tests_properties(system_bad_config_refused PROPERTIES LABELS system TIMEOUT 60)

# Record and replay: the record test makes the recording the others use.
set(rr_script ${CMAKE_CURRENT_SOURCE_DIR}/record_replay_test.sh)
set(rr_args $<TARGET_FILE_DIR:harrier_launch> ${PROJECT_SOURCE_DIR} ${out_dir})
# 60 s of the full stack, both planners included.
add_test(NAME system_record_full_stack COMMAND ${rr_script} record ${rr_args} 60)
add_test(NAME system_record_bad_files COMMAND ${rr_script} bad ${rr_args})
add_test(NAME system_replay_timing COMMAND ${rr_script} replay ${rr_args})
add_test(NAME system_estimator_replay COMMAND ${rr_script} estimator ${rr_args})
add_test(NAME system_mcap_independent_reader COMMAND ${rr_script} js ${rr_args})
set_tests_properties(system_record_full_stack PROPERTIES FIXTURES_SETUP harrier_recording)
set_tests_properties(system_record_bad_files system_replay_timing system_estimator_replay
                     system_mcap_independent_reader PROPERTIES FIXTURES_REQUIRED harrier_recording)
set_tests_properties(system_record_full_stack system_record_bad_files system_replay_timing
                     system_estimator_replay system_mcap_independent_reader PROPERTIES
                     LABELS system TIMEOUT 240 RUN_SERIAL TRUE)
# Two replays (1x, 2x) of ~45 s and ~25 s, each run once more after a machine stall.
set_tests_properties(system_replay_timing PROPERTIES TIMEOUT 400)

# Receding horizon flight: the short Fig. 8 experiment and a mission change.
set(mpc_script ${CMAKE_CURRENT_SOURCE_DIR}/mpc_flight_test.sh)
set(mpc_args $<TARGET_FILE_DIR:harrier_launch> ${PROJECT_SOURCE_DIR} ${out_dir})
add_test(NAME system_mpc_experiment COMMAND ${mpc_script} experiment ${mpc_args})
add_test(NAME system_mpc_mission_change COMMAND ${mpc_script} mission ${mpc_args})
add_test(NAME system_mpc_real_time_iterations COMMAND ${mpc_script} rti ${mpc_args})
add_test(NAME system_mpc_customize COMMAND ${mpc_script} customize ${mpc_args})
add_test(NAME system_mpc_payload COMMAND ${mpc_script} payload ${mpc_args})
add_test(NAME system_scenarios_short COMMAND ${mpc_script} scenarios ${mpc_args})
add_test(NAME system_console_interactive COMMAND ${mpc_script} console ${mpc_args})
set_tests_properties(system_mpc_experiment system_mpc_mission_change system_mpc_real_time_iterations system_mpc_customize
                     system_mpc_payload system_scenarios_short system_console_interactive PROPERTIES
                     LABELS system TIMEOUT 180 RUN_SERIAL TRUE)

# Hot standby failover: one trial of each fault kind in steady hover; the long
# campaign (30+ trials, both phases) is the documented harrier_failover command.
add_test(NAME system_failover_short
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/failover_test.sh $<TARGET_FILE_DIR:harrier_launch> ${out_dir})
set_tests_properties(system_failover_short PROPERTIES LABELS system TIMEOUT 300 RUN_SERIAL TRUE)

# Deployments over several hosts: the tools (no process started) and the six-host rig of
# network namespaces (root; skipped, exit 77, where namespaces cannot be made).
add_test(NAME deploy_tools
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deploy_tools_test.sh $<TARGET_FILE_DIR:harrier_launch>
                 ${PROJECT_SOURCE_DIR} ${out_dir})
set_tests_properties(deploy_tools PROPERTIES LABELS fast TIMEOUT 60 SKIP_RETURN_CODE 77)
add_test(NAME system_rig_flight
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/rig_flight_test.sh $<TARGET_FILE_DIR:harrier_launch>
                 ${PROJECT_SOURCE_DIR} ${out_dir})
set_tests_properties(system_rig_flight PROPERTIES LABELS system TIMEOUT 400 RUN_SERIAL TRUE
                     SKIP_RETURN_CODE 77)
# Faults no planner failover covers: the tracker's host cut in hover (io_bridge's hover hold),
# and the primary's host crashing in the plant's first 2 s (the standby ready before it).
foreach(mode cuts start)
  add_test(NAME system_rig_${mode}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/rig_faults_test.sh $<TARGET_FILE_DIR:harrier_launch>
                   ${PROJECT_SOURCE_DIR} ${out_dir} ${mode})
  set_tests_properties(system_rig_${mode} PROPERTIES LABELS system TIMEOUT 240 RUN_SERIAL TRUE
                       SKIP_RETURN_CODE 77)
endforeach()

# DDS Security (deploy/security_setup.sh, --security DIR): refusals at start-up, outsiders,
# secure flights, secure record and replay; the packet capture is a rig mode.
set(sec_script ${CMAKE_CURRENT_SOURCE_DIR}/security_test.sh)
set(sec_args $<TARGET_FILE_DIR:harrier_launch> ${PROJECT_SOURCE_DIR} ${out_dir})
add_test(NAME system_security_refusals COMMAND ${sec_script} refuse ${sec_args})
add_test(NAME system_security_intruders COMMAND ${sec_script} intruders ${sec_args})
add_test(NAME system_security_hover COMMAND ${sec_script} hover ${sec_args})
add_test(NAME system_security_mpc COMMAND ${sec_script} mpc ${sec_args})
add_test(NAME system_security_record_replay COMMAND ${sec_script} record ${sec_args})
add_test(NAME system_security_forged_permissions COMMAND ${sec_script} forged ${sec_args})
set_tests_properties(system_security_refusals system_security_intruders system_security_hover
                     system_security_mpc system_security_record_replay
                     system_security_forged_permissions PROPERTIES
                     LABELS system TIMEOUT 240 RUN_SERIAL TRUE)

# Attacks on the wire without credentials (tests/fuzz/wire_fuzz_test.sh), while the hover
# demo flies: 10^5 mutated datagrams of its own traffic (label fuzz), forged departures of
# the tracker, malformed fragments, the tracker's samples renumbered 2^40 and its
# announcement rewritten with a lease of 0 (label system). Need root for the capture (else
# skipped, 77).
set(wire_script ${PROJECT_SOURCE_DIR}/tests/fuzz/wire_fuzz_test.sh)
add_test(NAME wire_fuzz COMMAND ${wire_script} $<TARGET_FILE_DIR:harrier_launch> ${PROJECT_SOURCE_DIR}
                                ${out_dir} fuzz 100000 5000)
add_test(NAME system_wire_departure COMMAND ${wire_script} $<TARGET_FILE_DIR:harrier_launch>
                                            ${PROJECT_SOURCE_DIR} ${out_dir} departure 200 20)
add_test(NAME system_wire_fragment COMMAND ${wire_script} $<TARGET_FILE_DIR:harrier_launch>
                                           ${PROJECT_SOURCE_DIR} ${out_dir} fragment 100 20)
add_test(NAME system_wire_sequence COMMAND ${wire_script} $<TARGET_FILE_DIR:harrier_launch>
                                           ${PROJECT_SOURCE_DIR} ${out_dir} sequence 400 40)
add_test(NAME system_wire_rewrite COMMAND ${wire_script} $<TARGET_FILE_DIR:harrier_launch>
                                          ${PROJECT_SOURCE_DIR} ${out_dir} rewrite 200 20)
set_tests_properties(wire_fuzz PROPERTIES LABELS fuzz TIMEOUT 240 RUN_SERIAL TRUE SKIP_RETURN_CODE 77)
set_tests_properties(system_wire_departure system_wire_fragment system_wire_sequence
                     system_wire_rewrite PROPERTIES LABELS system
                     TIMEOUT 180 RUN_SERIAL TRUE SKIP_RETURN_CODE 77)

# The stack defined once: no scenario, deployment or campaign run drifts from it (seconds).
add_test(NAME system_stack_drift
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/stack_drift_test.sh $<TARGET_FILE_DIR:harrier_launch>
                 ${PROJECT_SOURCE_DIR} ${out_dir})
set_tests_properties(system_stack_drift PROPERTIES LABELS "fast;system" TIMEOUT 120)
