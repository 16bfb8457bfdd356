# amb_analysis.orbit_viewer parameters
/**:
  ros__parameters:
    output: out/orbits.rrd    # .rrd file; "spawn" = native viewer; "web" = web viewer on 127.0.0.1
    flush_rate: 20.0          # Hz, send_columns batches
    web_port: 9090
    grpc_port: 9876
    recorder_name: orbit_viewer   # its name in /amb/recorder_ack (unique per recorder)
    summary_path: ""          # JSON account of stored samples and gaps at shutdown ("" = none)
