# vehicle_sim (package motorcycle_sim): longitudinal motorcycle dynamics at
# the rear hub.  Typical values for a 1000 cc sport motorcycle with a rider,
# not one machine's data.  Values labelled "estimate" have no published
# source.  SI units; every float written as a float.
# These are also the node's built-in defaults (motorcycle_sim.vehicle.VehicleParams).
#   ros2 run motorcycle_sim vehicle_sim --ros-args --params-file params/vehicle_sim.yaml
/**:
  ros__parameters:
    rate_hz: 1000.0              # step rate on the node's clock, Hz (read-only; not used in lockstep)
    max_step: 1.0                # s: a longer (or backward) clock step is a jump, not integrated;
                                 # a shorter late tick on the timer is integrated in sub-steps of at most 1/rate_hz
    # lockstep (read-only, default false: step once per /clock tick for a conductor) and axis
    # (default z: the component of wheel/wrench's torque read, and of the twist published) are
    # left to the command line or the launch file: this file's values would override their -p.
    step_on_coupling: true       # paced: step as the stamps of wheel/wrench say, chain_drive_node's time
                                 # (read-only); false: on the timer alone
    mass_kg: 280.0               # about 200 kg wet (makers publish 190-210 kg) plus an 80 kg rider
    wheel_radius_m: 0.31         # 190/55 ZR17 rear: 0.32 m unloaded, about 0.31 m rolling (typical)
    rear_wheel_inertia_kgm2: 0.8 # with tyre, disc and sprocket (order of textbook values; estimate)
    front_wheel_inertia_kgm2: 0.6 # with tyre and two discs (estimate)
    front_wheel_radius_m: 0.30   # 120/70 ZR17 front (typical)
    rolling_resistance_coefficient: 0.015  # sport tyre on asphalt (typical 0.01-0.02)
    drag_area_m2: 0.30           # CdA, rider tucked in (typical 0.25-0.35 m^2)
    air_density_kg_m3: 1.2       # sea level, 20 degC
    grade_rad: 0.0               # road grade as an angle, + uphill
    limits:
      max_hub_torque_Nm: 10000.0 # wheel/torque beyond +-this is rejected
      max_brake_torque_Nm: 5000.0 # brake above this is rejected
    odom_frame_id: odom          # vehicle/odometry header.frame_id
    base_frame_id: base_link     # vehicle/odometry child_frame_id
