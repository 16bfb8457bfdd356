# amb_bringup.bag_recorder parameters (bringup --bag PATH sets output)
/**:
  ros__parameters:
    output: out/twin_bag      # bag directory to create (MCAP rosbag2); must not exist
    recorder_name: bag_recorder   # its name in /amb/recorder_ack (unique per recorder)
    summary_path: ""          # JSON account of stored samples and gaps at the end ("" = none)
