# engine_sim (package motorcycle_sim): engine, clutch and gearbox up to the
# driving sprocket.  Typical values for a 2010s-2020s 1000 cc inline-four
# superbike, not one machine's data: makers publish about 150 kW at
# 13000 rpm, 110-115 N*m at 10000-11000 rpm, a limiter at 14000-14500 rpm,
# primaries of 1.5-1.7 and six-speed boxes from about 2.6 down to 1.2.
# Values labelled "estimate" have no published source.  SI units; every
# float written as a float.
# These are also the node's built-in defaults (motorcycle_sim.engine.EngineParams).
#   ros2 run motorcycle_sim engine_sim --ros-args --params-file params/engine_sim.yaml
/**:
  ros__parameters:
    rate_hz: 1000.0              # step rate on the node's clock, Hz (read-only; not used in lockstep)
    max_step: 1.0                # s: a longer (or backward) clock step is a jump, not integrated;
                                 # a shorter late tick on the timer is integrated in sub-steps of at most 1/rate_hz
    # lockstep (read-only, default false: step once per /clock tick for a conductor) and axis
    # (default z: the component of engine/load_wrench's torque read, and of the twist published) are
    # left to the command line or the launch file: this file's values would override their -p.
    step_on_coupling: true       # paced: step as the stamps of engine/load_wrench say, chain_drive_node's time
                                 # (read-only); false: on the timer alone
    # Full-load (net, brake) crank torque, linear between points; the first
    # torque is held below the first speed (no idle/stall model), 0 above the
    # last.  rpm: 1000 3000 5000 7000 9000 11000 12000 13000 14000 14500.
    # Peak 115 N*m at 11000 rpm; 110 N*m at 13000 rpm = 149.7 kW, the peak power (typical).
    curve_speed_rad_s: [104.72, 314.16, 523.6, 733.04, 942.48, 1151.92, 1256.64, 1361.36, 1466.08, 1518.44]
    curve_torque_Nm: [50.0, 65.0, 80.0, 92.0, 105.0, 115.0, 113.0, 110.0, 98.0, 90.0]
    rev_limit_rad_s: 1518.44     # 14500 rpm: fuel cut at and above (typical); the engine is then motored
    # Closed-throttle drag c*w at the crank (friction and pumping), blended
    # as throttle*T_full - (1-throttle)*c*w: 25 N*m at 10000 rpm, a 1 L
    # engine's motoring torque for an FMEP of 2-3 bar (estimate).
    engine_braking_Nm_s_per_rad: 0.024
    crank_inertia_kgm2: 0.015    # crank, flywheel, alternator rotor, clutch basket, at the crank (estimate)
    gearbox_inertia_kgm2: 0.02   # gearbox past the clutch, at the countershaft (estimate)
    primary_ratio: 1.6           # crank turns per clutch-basket turn (typical 1.5-1.7)
    gear_ratios: [2.6, 2.0, 1.7, 1.45, 1.3, 1.2]   # first to sixth (typical)
    clutch_capacity_Nm: 250.0    # at the crank, about twice the peak torque (estimate of the usual margin)
    # Shift schedule on crank speed (0: off; the gear topic picks the gear).
    # E.g. 1413.7 (13500 rpm) up, 900.0 down; down must stay below up times
    # the smallest ratio step (here 1.2/1.3), or the schedule hunts.
    upshift_speed_rad_s: 0.0
    downshift_speed_rad_s: 0.0
    initial_gear: 1              # the gear until the first gear message (read-only)
    limits:
      max_load_torque_Nm: 5000.0 # engine/load_torque beyond +-this is rejected
