# yaml-language-server: $schema=schema.json
# What we recommend on a real cell: the paper's controller (Table II) with the force-velocity
# fusion estimator, which tracks the surface normal at the paper's printed speed, at standstill
# and on curved parts (docs/fusion.md). Edit the robot IP, the TCP, the start pose and the path
# for your cell; measure the friction coefficient on it (ur-surface identify) and set the
# payload in PolyScope before you run.
#
# Units are SI (m, s, N, Nm, rad); poses are UR poses [x, y, z, rx, ry, rz] = position [m] +
# rotation vector [rad] at the TCP, in the robot's base frame unless a key says otherwise.
# Override on the command line: --set estimator.fusion.friction=0.2.

robot:                        # the follower arm and its servoL stream
  ip: 192.168.1.100           # controller IP address (--robot-ip overrides it)
  frequency: 500              # [Hz] control rate: 500 e-series, 125 CB3
  lookahead_time: 0.1         # [s] servoL lookahead time, UR range [0.03, 0.2]
  gain: 300                   # [-] servoL proportional gain, UR range [100, 2000]
  watchdog_min_frequency: 10  # [Hz] robot-side watchdog: the arm stops if not kicked this often
  tcp_offset_flange: [0.0, 0.0, 0.1, 0.0, 0.0, 0.0]  # [m, rad] TCP (tool tip) in the flange frame
  force_sign: 1               # [-] +1: actual_TCP_force is the wrench the environment exerts on
                              #     the tool (UR's convention); -1 if the cell measures the opposite
  deadline_tolerance: 0.1     # [-] a host period above 1.1 x nominal counts as a deadline miss
  realtime:                   # tried when servoing paced (hardware or --paced); never required
    priority: 80              # [-] SCHED_FIFO priority (0: do not ask)
    cpu: null                 # [-] pin the servo thread to this CPU (-1: last CPU; null: no pinning)

estimator:                    # surface-normal estimator (Sec. III); --estimator picks the name
  name: fusion                # ial | rgd | rgd-re | rgd-n | fusion (recommended)
  ial:                        # integral adaptive law, eq. 4-5 (Table I)
    gamma: 1.0                # [-] adaptation gain
    beta: 0.8                 # [1/s] forgetting rate of L
  rgd:                        # Riemannian gradient descent, eq. 10-11 (Table I)
    gamma: 250.0              # [s/m^2] step gain
  rgd-re:                     # RGD with Kreisselmeier regressor extension, eq. 12-15 (Table I)
    gamma: 1.0e6              # [-] step gain
    a: 5.0                    # [1/s] Kreisselmeier filter coefficient
  rgd-n:                      # speed-normalised RGD (ur_surface.estimators.rgd_n)
    gamma: 10.0               # [1/s] error decays at about gamma/2
    v_min: 0.005              # [m/s] below this contact speed the update fades out
  fusion:                     # force-velocity fusion (ur_surface.estimators.fusion; docs/fusion.md)
    gamma: 20.0               # [1/s] rate (0.05 s)
    curvature_gain: 3.0       # [1/s^2] curvature learning: no lag on curved parts (0: off)
    friction: 0.06            # [-] tool on surface: measure it (ur-surface identify); an error
                              #     d tilts the estimate along the slip by about atan(d)
    friction_rate: 0.0        # [1/s] online friction learning: only for parts that do not move
    tool_mass: 0.9            # [kg] the payload mass set in PolyScope (inertia compensation)
    force_min: 1.0            # [N] below this normal force the estimate is held
    force_noise: 0.3          # [N] F/T noise of the 500 Hz reading
    surface_speed: 0.01       # [m/s] how fast the part may move along its normal
    fixed_part: true          # the part is clamped and does not move: fusion then learns the F/T
                              #     drift, the payload error and the contact's give from the
                              #     sliding, at slow speeds too. Set false for a part that moves
                              #     (on a turntable, held by a second robot): docs/fusion.md

controller:                   # adaptive admittance (eq. 16, ref. [21]), gains aligned to n_hat
  position:                   # Table II, position; base frame, Algorithm 2
    k_free: 270.0             # [N/m] stiffness in the surface plane
    k_contact: 0.0            # [N/m] stiffness along the normal (0: pure force control)
    d_free: 500.0             # [N s/m] damping in the surface plane
    d_contact: 225.0          # [N s/m] damping along the normal
    m_free: 2.5               # [kg] virtual mass in the surface plane
    m_contact: 2.5            # [kg] virtual mass along the normal
  orientation:                # Table II, orientation; base frame, Algorithm 2
    k_free: 50.0              # [N m/rad] rotational stiffness about in-plane axes
    k_contact: 50.0           # [N m/rad] rotational stiffness about the normal
    d_free: 150.0             # [N m s/rad] rotational damping about in-plane axes
    d_contact: 100.0          # [N m s/rad] rotational damping about the normal
    m_free: 0.25              # [kg m^2] virtual inertia about in-plane axes
    m_contact: 0.25           # [kg m^2] virtual inertia about the normal
  desired_force: 10.0         # [N] force the tool applies into the surface: f_d = -10 N * n_hat
  contact_offset_tcp: [0.0, 0.0, 0.0]  # [m] contact point e_r in the TCP frame (eq. 2)
  dt_clamp: [0.5, 2.0]        # [-] measured sample spacing used as dt, clamped to x nominal

task:                         # the run's phases
  start_pose_base: [0.45, 0.0, 0.215, 3.14159265, 0.0, 0.0]  # [m, rad] above the plate centre,
                              #     tool z pointing down (base frame)
  move_speed: 0.1             # [m/s] moveL to the start pose
  move_acceleration: 0.5      # [m/s^2]
  zero_ft_rest: 0.2           # [s] at rest before the F/T sensor is zeroed
  approach_speed: 0.005       # [m/s] along the start tool's +z until contact
  approach_max_distance: 0.05 # [m] no contact within this: fault NO_CONTACT
  contact_force_threshold: 2.0  # [N] contact when the force along the tool axis reaches this
  contact_confirm_ticks: 3    # [ticks] ... on this many ticks in a row (F/T noise)
  settle_duration: 1.0        # [s] at the path start while the force rises to f_d
  follow_duration: 60.0       # [s] on the path (paper: 60 s)
  contact_lost_time: 0.5      # [s] normal force below 1 N this long in follow: fault (0: off)
  retract_distance: 0.05      # [m] along the estimated outward normal
  retract_speed: 0.02         # [m/s]
  path:
    kind: circle              # circle | csv
    circle:                   # in the start tool's xy plane, through the contact point
      radius: 0.05            # [m] (paper: 50 mm)
      frequency: 0.05         # [Hz] revolutions per second (paper: 0.05 Hz, ~16 mm/s)
      ramp_time: 2.0          # [s] the angular speed ramps in smoothly
      direction: 1            # [-] +1 counter-clockwise about the start tool z, -1 clockwise
    csv:                      # used when kind: csv
      file: null              # CSV of t,x,y,z,rx,ry,rz [s, m, rad] (relative to this file)
      frame: start_tool       # start_tool: relative to the contact pose | base: absolute

limits:                       # safety (ur_surface.safety.LimitsConfig); others: defaults
  force_soft: 30.0            # [N] |f_ext| above this: back off (lower f_d)
  force_hard: 50.0            # [N] |f_ext| at this: stop (fault)
  max_tcp_speed: 0.25         # [m/s] commanded TCP speed clamp
  workspace_min: [-1.0, -1.0, -0.2]  # [m] allowed TCP box, base frame
  workspace_max: [1.0, 1.0, 1.2]     # [m] allowed TCP box, base frame
  max_tilt: 0.6               # [rad] tool z-axis from its start direction (fault beyond)

log:
  directory: logs             # one .npz per run (ur_surface.log)
  name: null                  # null: <UTC time>_<estimator>

plate:                        # the second robot (ur_surface.plate.PlateMotionConfig)
  amplitude: 0.2617993877991494   # [rad] pi/12 (Sec. V)
  frequency: 0.07957747154594767  # [Hz] 1/(4 pi) (Sec. V)
  phase: 0.0                  # [rad] phi of theta = r(t) A sin(2 pi f t + phi) (paper: 0)
  ramp_in: 2.0                # [s] smooth amplitude ramp-in
  ramp_out: 2.0               # [s] smooth amplitude ramp-out
  duration: 70.0              # [s] total plate motion (covers approach + 60 s follow)

sim:                          # the simulated cell (ur_surface_sim.params.SimConfig); others: defaults
  seed: 0                     # [-] seed of every random stream (F/T noise, drift direction)
  paced: false                # advance the world in real time (--paced sets it)
  # The force errors of a real cell, at realistic levels (each 0 / null = off, the default):
  contact:
    friction: 0.05            # [-] tool tip on the plate, along the plate's local x axis
    friction_y: 0.065         # [-] ... along its local y: a directional finish (ground, brushed
                              #     sheet) makes friction depend on the direction; 30 % assumed
  ft:                         # the e-series built-in F/T sensor as actual_TCP_force reports it
    # noise 0.3 N (the default): UR5e datasheet force precision 3.5 N, accuracy 4.0 N over a
    # 50 N range are worst cases over the range; the 500 Hz reading's white noise is smaller
    bias_drift: 0.0083        # [N/s] 0.5 N/min after zeroing: the sensor is relative and drifts
                              #     with temperature (UR: zero it right before contact; users
                              #     report N-level offsets over minutes, within the 4 N accuracy)
    payload_mass_error: 0.1   # [kg] assumed: a payload entered by hand or estimated 0.1 kg off
                              #     (a tool weighed without its cable, a hose); not published
    payload_cog_error: [0.0, 0.0, 0.01]  # [m] centre of gravity 10 mm off along the tool axis
    filter_time_constant: 0.01  # [s] UR filters actual_TCP_force and does not publish how;
                              #     assumed 10 ms (5 samples at 500 Hz), cf. the latency of
                              #     built-in sensors' filtering (Bota Systems' comparison)
    tool_mass: 1.0            # [kg] tool beyond the sensor (e.g. a small spindle or probe):
                              #     its inertial force -m a is not compensated by UR
