# The whole SlipGuard graph for replayed (or simulated) trials:
#   both legs' imu_ingest + slip_detector, both shoes' shoe_ingest + contact_estimator,
#   balance_controller, and rokad_driver with rokad_sim on python-can's virtual bus.
# python-can's virtual bus lives inside one process, so driver and simulated device share the
# process "rokad"; on a real device (socketcan) they run apart and rokad_sim is not started.
# Every node but the simulated device (it stands for hardware) runs on /clock (use_sim_time):
# the replayed stamps are simulation time, and the driver expires an AssistCommand at its
# stamp + duration on the node clock.
# The slip detectors load the gait_sim profile (config/slip_detector_gait_sim.yaml: gamma
# calibrated on simulated normal walking, heel-strike blanking) because this graph replays
# gait_sim trials; for a lab's own recordings use slip_calibrate's output instead.
# Processes (8 instead of 10; every process spins slip_bringup's make_executor, the
# EventsExecutor by default, ~4x less CPU per callback than the SingleThreadedExecutor here):
#   control: both slip_detectors + balance_controller: the 1 kHz critical path in one process
#            (SlipState goes intra-process, no DDS hop between processes; ~25 % less CPU than a
#            process each, measured by bench/bench_e2e_soak.py --per-node); one Python thread
#            carries ~2 x 1 kHz here, about half a core
#   left_contact, right_contact: a contact_estimator each (the ~3 ms patch solves of the two
#            shoes run on both cores)
#   rokad:   rokad_driver + rokad_sim (python-can's virtual bus is in-process)
#   the four ingest nodes stay a process each: together they take 12k raw samples/s at 1x,
#   more than one Python thread can carry for a fast replay
# Real time (off here): a node's `rt_priority: N` makes its process SCHED_FIFO before it spins
#   (slip_bringup.core.realtime; `slip_pipeline launch full --rt-priority 40` gives 40 to
#   every node that sets none). Measured on this 2-core host with another session busy: LegImu -> CAN frame
#   p99 3.2-3.6 ms with the chain at 40 and rokad at 45, against up to 20 ms (grouped) and
#   210 ms (a process per node) without; but SCHED_FIFO costs these multi-threaded Python
#   processes ~30 % more CPU (the rokad pair 0.36 -> 0.47 cores, GIL hand-overs between
#   threads that now run at once), and in a 1x soak of this graph the normal-priority ingest
#   and contact processes starved behind them and fell minutes behind. Use it on a host with
#   CPU to spare for the rest of the graph. Every node process runs a 1 ms GIL switch
#   interval in any case (Python's default is 5 ms).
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
    # SmartShoe at 200 Hz: the quasi-static patch solve takes ~3 ms a frame, so 1 kHz would
    # need 3 cores for the two contact estimators alone (the COP/ZMP needs no more than 200 Hz)
    parameters: {use_sim_time: true, input_reliability: reliable, input_depth: 1000,
                 decimation: 5}
  - label: right_shoe_ingest
    package: shoe_contact
    executable: shoe_ingest
    namespace: /right
    params: [subject.yaml, shoe_geometry.yaml, shoe_ingest.yaml]
    # SmartShoe at 200 Hz: the quasi-static patch solve takes ~3 ms a frame, so 1 kHz would
    # need 3 cores for the two contact estimators alone (the COP/ZMP needs no more than 200 Hz)
    parameters: {use_sim_time: true, input_reliability: reliable, input_depth: 1000,
                 decimation: 5}
  - label: left_slip_detector
    package: slip_detection
    executable: slip_detector
    namespace: /left
    params: [subject.yaml, slip_detector.yaml, slip_detector_gait_sim.yaml]
    parameters: {use_sim_time: true}
    process: control
  - label: right_slip_detector
    package: slip_detection
    executable: slip_detector
    namespace: /right
    params: [subject.yaml, slip_detector.yaml, slip_detector_gait_sim.yaml]
    parameters: {use_sim_time: true}
    process: control
  - label: left_contact_estimator
    package: shoe_contact
    executable: contact_estimator
    namespace: /left
    params: [subject.yaml, shoe_geometry.yaml, contact_estimator.yaml]
    parameters: {use_sim_time: true}
    process: left_contact
  - label: right_contact_estimator
    package: shoe_contact
    executable: contact_estimator
    namespace: /right
    params: [subject.yaml, shoe_geometry.yaml, contact_estimator.yaml]
    parameters: {use_sim_time: true}
    process: right_contact
  - label: balance_controller
    package: balance_control
    executable: balance_controller
    params: [subject.yaml, balance_controller.yaml]
    # AssistCommands live 0.2 s (config: 50 ms): the rokad process, which simulates the device
    # at 1 kHz in Python, took up to ~0.1 s of sim time to take a command during replays here;
    # the driver still drops a command 0.1 s after its arrival (command_timeout)
    parameters: {use_sim_time: true, assist.command_duration: 0.2}
    process: control
  - label: rokad_driver
    package: rokad_driver
    executable: rokad_driver
    params: [subject.yaml, rokad_driver.yaml]
    # 1 s device status/heartbeat watchdogs: ten Python processes share two non-real-time
    # cores here and the rokad process stalled for more than 0.3 s during replays (the
    # defaults in config/rokad_driver.yaml are 50 ms / 0.3 s; use 10-20 ms on an RT host).
    # command_timeout (wall time after arrival) 1 s as well: make demo replays at 0.1x, so
    # balance_controller's 100 Hz of bag time arrive every 0.1 s of wall time, right at the
    # 0.1 s default: STALE_COMMAND flickered between stances. A command still expires at its
    # stamp + duration (0.2 s) on the replay's clock.
    parameters: {use_sim_time: true, status_timeout: 1.0, heartbeat_timeout: 1.0,
                 command_timeout: 1.0}
    process: rokad
  - label: rokad_sim
    package: rokad_driver
    executable: rokad_sim
    params: [subject.yaml, rokad_sim.yaml]
    parameters: {command_timeout: 1.0, heartbeat_timeout: 1.0}   # firmware watchdogs, as above
    process: rokad
