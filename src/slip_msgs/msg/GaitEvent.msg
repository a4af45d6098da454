# A gait event of one leg (seed ch. 5.4.2, 5.5.3), or a ground-truth event in simulated bags.
uint8 HEEL_STRIKE = 1       # initial contact of the heel
uint8 HEEL_OFF = 2          # heel leaves the floor (end of the slip test window)
uint8 TOE_OFF = 3           # foot leaves the floor (start of swing)
uint8 SLIP_ONSET = 4        # ground truth only: the heel starts to slide
uint8 SLIP_END = 5          # ground truth only: the heel stops sliding or leaves the floor

std_msgs/Header header      # stamp = sample time at which the event happened (not when detected)
string side                 # "left" or "right"
uint8 event                 # one of the constants above
float64 stride_time         # [s] time since the previous event of the same kind on this side; NaN if none
float64 detection_delay     # [s] publication sample time minus header.stamp (0 for ground truth)
