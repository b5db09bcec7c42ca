# Parameters of the servo loop, read by `vs launch` (first: --params-file and --set override
# it) and by launch/servo.launch.xml. Keys match each node in any namespace (/**/NAME), so
# /left/actuator and /right/actuator read the same file. Values are the nodes' defaults;
# edit a copy for your rig and pass it with --params-file (or the launch file's `params`).
/**/tracker:
  ros__parameters:
    threshold: 20            # DN: illuminated above (runtime)
    roi_half_size: 32        # px: area of interest around the last centroid (runtime)
    min_pixels: 3            # fewest lit pixels of a marker (runtime)
/**/controller:
  ros__parameters:
    kind: auto               # auto (deadbeat up to one frame of actuation delay, else rst), p, deadbeat, rst
    model: paper             # design model: a model file or a built-in
    interaction_gain: 100.0  # K_I, px/rad (from `vs launch calibrate`)
    motor_velocity_gain: 1.0 # K_M, rad/s per unit command
    command_limit: 100.0     # |u| bound (anti-windup): the actuator's limit
/**/actuator:
  ros__parameters:
    command_limit: 100.0     # |drive|, command units (runtime; .inf: none)
    rate_limit: 100000.0     # drive change per s (runtime; .inf: none)
    watchdog_periods: 5      # frames without a command before drive 0 (runtime)
    max_command_age: 0.1     # s: older commands are refused (runtime)
    board_watchdog_periods: 10  # serial: the board's own watchdog (read at configure)
    # position_min / position_max (rad or m): the stage's travel; the serial driver refuses
    # to configure until they are set (numbers, or -.inf/.inf for none)
/**/sim:
  ros__parameters:
    model: paper             # the simulated rig: a model file or a built-in
/**/recorder:
  ros__parameters:
    niceness: 10             # lower CPU priority than the loop
