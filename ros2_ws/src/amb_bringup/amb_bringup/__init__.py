"""The front door of the AMB twin, no physics: processes and recording.

- :mod:`amb_bringup.supervisor`: start, watch and stop node processes;
- :mod:`amb_bringup.bringup`: ``python -m amb_bringup.bringup MACHINE.yaml``;
- :mod:`amb_bringup.twin_demo`: the twin demo's main, with its ROS client
  (:mod:`amb_bringup.demo_client`) and its summary and verdict
  (:mod:`amb_bringup.demo_summary`);
- :mod:`amb_bringup.bag_recorder`: every twin topic to an MCAP rosbag2
  (:mod:`amb_bringup.bag_file` writes it).

Imports the other three packages; none imports it.
"""
