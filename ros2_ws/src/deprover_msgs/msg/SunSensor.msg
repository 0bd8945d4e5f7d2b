# Coarse sun sensor on Body B.
std_msgs/Header header          # stamp = sim time of the sample
float64 sun_angle_rad           # sun direction angle in the Body B frame, X-Z plane [rad]
float64 irradiance_w_m2         # measured irradiance on the sensor [W/m^2]
bool sun_visible                # false: sun outside the field of view / eclipsed
