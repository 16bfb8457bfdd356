# amb_model.model_node parameters (python -m amb_model.model_node --ros-args --params-file ...)
# Paths are relative to the working directory (the repository root for make / bringup).
/**:
  ros__parameters:
    machine: config/machines/rig_two_bearing.yaml
    mode: lockstep            # lockstep (the model is the clock) | realtime (wall timer at dt)
    dt: 1.0e-4                # s
    initial_offset: [0.0, -1.0e-4]   # m, rigid start offset [x, y]
    initial_speed: 0.0        # rad/s
    speed: 0.0                # rad/s, run-up target (live; also /amb/speed_command)
    acceleration: 0.0         # rad/s^2, 0 = jump
    speed_resolution: 1.0     # rad/s between rebuilds of the exact step
    actuator_law: linear      # linear | nonlinear (eq. 6, amplifier limits)
    input_delay_steps: 0
    sensor_noise: 0.0         # m rms
    noise_seed: 0
    current_timeout: 0.2      # s wall
    min_subscribers: 1
    max_steps: 0              # 0 = run on
    status_period: 0.1        # s wall
