# The whole SlipGuard graph for replayed (or simulated) trials:
#   both legs' imu_ingest + slip_detector, both shoes' shoe_ingest + contact_estimator,
#   balance_controller, and rokad_driver with rokad_sim on python-can's virtual bus.
# python-can's virtual bus lives inside one process, so driver and simulated device share the
# process "rokad"; on a real device (socketcan) they run apart and rokad_sim is not started.
# Start: slip_pipeline launch full [--single-process]   (make demo does it for you)
graph: full
description: raw sensors -> ingest -> slip detection / contact -> balance control -> ROKAD on CAN
nodes:
  - label: left_imu_ingest
    package: slip_detection
    executable: imu_ingest
    namespace: /left
    params: [subject.yaml, imu_ingest.yaml]
    parameters: {input_reliability: reliable, input_depth: 1000}
  - label: right_imu_ingest
    package: slip_detection
    executable: imu_ingest
    namespace: /right
    params: [subject.yaml, imu_ingest.yaml]
    parameters: {input_reliability: reliable, input_depth: 1000}
  - label: left_shoe_ingest
    package: shoe_contact
    executable: shoe_ingest
    namespace: /left
    params: [subject.yaml, shoe_geometry.yaml, shoe_ingest.yaml]
    parameters: {input_reliability: reliable, input_depth: 1000}
  - label: right_shoe_ingest
    package: shoe_contact
    executable: shoe_ingest
    namespace: /right
    params: [subject.yaml, shoe_geometry.yaml, shoe_ingest.yaml]
    parameters: {input_reliability: reliable, input_depth: 1000}
  - label: left_slip_detector
    package: slip_detection
    executable: slip_detector
    namespace: /left
    params: [subject.yaml, slip_detector.yaml]
  - label: right_slip_detector
    package: slip_detection
    executable: slip_detector
    namespace: /right
    params: [subject.yaml, slip_detector.yaml]
  - label: left_contact_estimator
    package: shoe_contact
    executable: contact_estimator
    namespace: /left
    params: [subject.yaml, shoe_geometry.yaml, contact_estimator.yaml]
  - label: right_contact_estimator
    package: shoe_contact
    executable: contact_estimator
    namespace: /right
    params: [subject.yaml, shoe_geometry.yaml, contact_estimator.yaml]
  - label: balance_controller
    package: balance_control
    executable: balance_controller
    params: [subject.yaml, balance_controller.yaml]
  - label: rokad_driver
    package: rokad_driver
    executable: rokad_driver
    params: [subject.yaml, rokad_driver.yaml]
    process: rokad
  - label: rokad_sim
    package: rokad_driver
    executable: rokad_sim
    params: [subject.yaml, rokad_sim.yaml]
    process: rokad
