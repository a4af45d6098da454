# The five IMUs of one leg at one sample time (seed Fig. 5.2(b)), aligned by imu_ingest.
#
# Segment frames (sagittal plane, body upright, z always points to the body's LEFT so that
# angular_velocity.z is the rate of the seed's clockwise-positive absolute angles q1, q2):
#   thigh_* and shank_*: x along the segment pointing proximal (superior),
#                        y anterior (perpendicular to the segment in the sagittal plane), z left.
#   heel:                x along the foot pointing anterior (toward the toes),
#                        y inferior (toward the sole), z left.
# Each sensor's mounting rotation is applied by imu_ingest from config/imu_ingest.yaml.
std_msgs/Header header      # stamp = common sample time of the five samples; frame_id = "<side>_leg"
string side                 # "left" or "right"
ImuSample thigh_proximal    # I_t1, upper thigh near the hip
ImuSample thigh_distal      # I_t2, lower thigh, d_t below I_t1
ImuSample shank_proximal    # I_s1, upper shank near the knee
ImuSample shank_distal      # I_s2, lower shank, d_s below I_s1
ImuSample heel              # I_h, on the shoe heel
float64 max_skew            # [s] largest |sample stamp - header.stamp| among the five samples
uint32 sequence             # [-] count of LegImu frames published by this ingest instance
