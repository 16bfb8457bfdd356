# amb_controller.controller_node parameters
/**:
  ros__parameters:
    machine: config/machines/rig_two_bearing.yaml
    dt: 1.0e-4                # s, must equal the model's dt
    method: tustin            # tustin | zoh
    gain_scale: 1.0           # live
    enabled: true
    watchdog_timeout: 0.5     # s
    status_period: 0.2        # s
