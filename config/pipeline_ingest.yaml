# Ingest graph: both legs' imu_ingest and both shoes' shoe_ingest, set up for lossless replay
# from `slip_bag play` (reliable inputs). Start: slip_pipeline launch ingest [--single-process]
graph: ingest
description: raw IMUs and smart shoes of both legs -> /{side}/imu/leg and /{side}/shoe/state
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
