# Contact switches at the corners of both bodies (true = touching the ground).
# Corner order: A0..A3 then B0..B3 (each body: bottom-left, bottom-right, top-right, top-left
# in its own frame).
std_msgs/Header header          # stamp = sim time of the sample
bool[8] closed                  # switch state per corner [-]
