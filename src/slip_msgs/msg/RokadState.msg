# State of the ROKAD knee device as seen by rokad_driver (seed ch. 6.6-6.7, Table 6.1).
uint8 STATE_DISARMED = 0          # safe state, assist refused
uint8 STATE_ARMED = 1             # armed, waiting for an assist command (safe output)
uint8 STATE_ASSISTING = 2         # clutch engaged, torque applied
uint8 STATE_FAULT = 3             # safe state until clear_fault
uint8 STATE_ESTOP = 4             # emergency stop latched, safe state

uint32 FAULT_STALE_COMMAND = 1  # fault bit
uint32 FAULT_STALE_STATUS = 2  # fault bit
uint32 FAULT_CRC = 4  # fault bit
uint32 FAULT_COUNTER = 8  # fault bit
uint32 FAULT_CAN_ERROR = 16  # fault bit
uint32 FAULT_BUS_OFF = 32  # fault bit
uint32 FAULT_DEVICE = 64  # fault bit
uint32 FAULT_ESTOP = 128  # fault bit
uint32 FAULT_LIMIT = 256  # fault bit
uint32 FAULT_BAD_COMMAND = 512  # fault bit

std_msgs/Header header            # stamp = time of the device status frame this state reflects
string side                       # leg that wears the device
uint8 state                       # STATE_*
uint32 fault_flags                # OR of FAULT_* (host and device side)
bool clutch_engaged               # disc-brake clutch engaged (motor coupled to the knee)
float64 knee_angle                # [rad] knee potentiometer, flexion positive
float64 knee_velocity             # [rad/s]
float64 spring_deflection         # [rad] series-elastic spring deflection
float64 spring_torque             # [N m] 166 N m/rad * deflection, flexion positive
float64 motor_velocity            # [rad/s] motor side, before the 80:1 harmonic drive
float64 motor_current             # [A]
float64 commanded_torque          # [N m] torque the host last sent, after saturation
float64 command_age               # [s] since the last valid AssistCommand
float64 status_age                # [s] since the last valid device status frame
string last_safety_event          # human-readable reason of the last transition to a safe state
