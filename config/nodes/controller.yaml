# amb_controller.controller_node parameters
/**:
  ros__parameters:
    machine: config/machines/rig_two_bearing.yaml
    dt: 0.0                   # s, 0 = the machine file's twin.dt; must equal the model's
    method: tustin            # tustin | zoh
    gain_scale: 1.0           # live
    enabled: true
    watchdog_timeout: 0.5     # s
    status_period: 0.2        # s
    allow_unstable: false     # refuse a law whose sampled loop is unstable at dt
