# bag_recorder: every topic of the system to a rosbag2 bag (MCAP storage, metadata version 9).
# Parameters: deprover_sim.nodes.bag_recorder.RecorderSettings (bag_path is required).
bag_recorder:
  ros__parameters:
    use_sim_time: true
