# amb_analysis.analysis_node parameters
/**:
  ros__parameters:
    machine: config/machines/rig_two_bearing.yaml
    output_dir: out/analysis
    speed_min_rpm: 0.0
    speed_max_rpm: 30000.0
    n_speeds: 61
    speed_rpm: 0.0            # root locus, static response, sensitivity
    nodes: [-1]               # unbalance response nodes, [-1] = the bearings' sensor nodes
    gain_min: 0.1
    gain_max: 3.0
    n_gains: 60
    n_modes: 0                # 0 = the machine file's model.n_modes
    bearing: ""               # sensitivity, "" = every bearing
    frequency_max_hz: 3000.0
    n_frequencies: 400
