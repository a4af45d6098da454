# The whole SlipGuard graph for replayed (or simulated) trials:
#   both legs' imu_ingest + slip_detector, both shoes' shoe_ingest + contact_estimator,
#   balance_controller, and rokad_driver with rokad_sim on python-can's virtual bus.
# python-can's virtual bus lives inside one process, so driver and simulated device share the
# process "rokad"; on a real device (socketcan) they run apart and rokad_sim is not started.
# Every node but the simulated device (it stands for hardware) runs on /clock (use_sim_time):
# the replayed stamps are simulation time, and the driver expires an AssistCommand at its
# stamp + duration on the node clock.
# Start: slip_pipeline launch full [--single-process]   (make demo does it for you)
graph: full
description: raw sensors -> ingest -> slip detection / contact -> balance control -> ROKAD on CAN
nodes:
  - label: left_imu_ingest
    package: slip_detection
    executable: imu_ingest
    namespace: /left
    params: [subject.yaml, imu_ingest.yaml]
    parameters: {use_sim_time: true, input_reliability: reliable, input_depth: 1000}
  - label: right_imu_ingest
    package: slip_detection
    executable: imu_ingest
    namespace: /right
    params: [subject.yaml, imu_ingest.yaml]
    parameters: {use_sim_time: true, input_reliability: reliable, input_depth: 1000}
  - label: left_shoe_ingest
    package: shoe_contact
    executable: shoe_ingest
    namespace: /left
    params: [subject.yaml, shoe_geometry.yaml, shoe_ingest.yaml]
    parameters: {use_sim_time: true, input_reliability: reliable, input_depth: 1000}
  - label: right_shoe_ingest
    package: shoe_contact
    executable: shoe_ingest
    namespace: /right
    params: [subject.yaml, shoe_geometry.yaml, shoe_ingest.yaml]
    parameters: {use_sim_time: true, input_reliability: reliable, input_depth: 1000}
  - label: left_slip_detector
    package: slip_detection
    executable: slip_detector
    namespace: /left
    params: [subject.yaml, slip_detector.yaml]
    parameters: {use_sim_time: true}
  - label: right_slip_detector
    package: slip_detection
    executable: slip_detector
    namespace: /right
    params: [subject.yaml, slip_detector.yaml]
    parameters: {use_sim_time: true}
  - label: left_contact_estimator
    package: shoe_contact
    executable: contact_estimator
    namespace: /left
    params: [subject.yaml, shoe_geometry.yaml, contact_estimator.yaml]
    parameters: {use_sim_time: true}
  - label: right_contact_estimator
    package: shoe_contact
    executable: contact_estimator
    namespace: /right
    params: [subject.yaml, shoe_geometry.yaml, contact_estimator.yaml]
    parameters: {use_sim_time: true}
  - label: balance_controller
    package: balance_control
    executable: balance_controller
    params: [subject.yaml, balance_controller.yaml]
    parameters: {use_sim_time: true}
  - label: rokad_driver
    package: rokad_driver
    executable: rokad_driver
    params: [subject.yaml, rokad_driver.yaml]
    # 0.3 s device-status watchdog: ten Python processes share two non-real-time cores here
    # and stall for up to ~200 ms under load (config/rokad_driver.yaml: 50 ms; 10-20 ms on an
    # RT host)
    parameters: {use_sim_time: true, status_timeout: 0.3}
    process: rokad
  - label: rokad_sim
    package: rokad_driver
    executable: rokad_sim
    params: [subject.yaml, rokad_sim.yaml]
    parameters: {command_timeout: 0.3}   # firmware host-command watchdog, as above
    process: rokad
