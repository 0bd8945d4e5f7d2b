# Planar rigid-body state in the world X-Z plane (X along the ground, positive toward the
# hinge side of the closed rover; Z up, ground at z = 0). Pitch is the rotation about +Y,
# positive rotating +X toward +Z (counter-clockwise when seen with Y into the page).
float64 x_m            # centre-of-mass X position [m]
float64 z_m            # centre-of-mass Z position [m]
float64 pitch_rad      # body orientation angle [rad]
float64 vx_mps         # centre-of-mass X velocity [m/s]
float64 vz_mps         # centre-of-mass Z velocity [m/s]
float64 omega_radps    # angular rate about +Y [rad/s]
