# bag_recorder: every topic of the system to a rosbag2 bag (MCAP storage, metadata version 9).
bag_recorder:
  ros__parameters:
    use_sim_time: true
    bag_path: ''                   # required: the bag folder to create (never overwritten)
    reliable_sensors: true         # as the system's sensors (lockstep: reliable)
