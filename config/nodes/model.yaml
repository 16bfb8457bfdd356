# amb_model.model_node parameters (python -m amb_model.model_node --ros-args --params-file ...)
# Paths are relative to the working directory (the repository root for make / bringup).
/**:
  ros__parameters:
    machine: config/machines/rig_two_bearing.yaml
    mode: lockstep            # lockstep (the model is the clock) | realtime (deadlines at dt)
    dt: 0.0                   # s, 0 = the machine file's twin.dt (the rig: 2e-5 s)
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
    on_missing_current: wait  # wait (never step without the answer) | zero | hold (counted)
    recorders: 0              # lockstep: recorders that must ack before the run (and keep up)
    recorder_window: 1000     # samples a recorder may lag before the model waits (< 10000)
    min_subscribers: 1
    max_steps: 0              # 0 = run on
    status_period: 0.1        # s wall
    realtime_warmup: 0.5      # s of rotor time stepped sample by sample before the realtime clock
