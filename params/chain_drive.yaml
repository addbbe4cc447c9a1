# chain_drive: the paper's fitted constants and the named sprocket sets.
#
# A ROS 2 parameter file: `ros2 run chain_drive chain_drive_node --ros-args
# --params-file params/chain_drive.yaml`, and `chain-model eval --params ...`
# reads the same file.  Units: m, N*m, rad/s, W; Table 1 in percent as the
# paper prints it, Tables 2-3 as printed.
chain_drive:
  ros__parameters:
    # Which set below is fitted; "" uses driving_teeth / driven_teeth /
    # chain_links as given.
    sprocket_set: "16-40"
    driving_teeth: 16
    driven_teeth: 40
    chain_links: 120
    pitch: 0.015875              # 5/8 in chain (the paper rounds to 15.9 mm)
    reference_driving_teeth: 16  # N1_0 of eq. 8
    reference_driven_teeth: 40   # N2_0 of eq. 8

    sprocket_sets:
      # The 16/40 validation rig (120 links, 727.6 mm centres), the 300 km/h
      # run (15/36), the 20/20 extrapolation case, the corners of the fitted
      # range; links chosen for about the rig's centre distance.
      names:         ["16-40", "15-36", "20-20", "16-38", "16-45", "18-38", "18-45"]
      driving_teeth: [16, 15, 20, 16, 16, 18, 18]
      driven_teeth:  [40, 36, 20, 38, 45, 38, 45]
      chain_links:   [120, 118, 112, 118, 122, 120, 124]

    efficiency:          # eq. 8, Table 1 (percent)
      c: 98.687
      m1: -0.37372
      m2: -0.90772
      a1: 4.7222
      a2: 5.4665
      a: 5.09435         # shared coefficient, model.teeth_coefficient_form: shared

    tension_efficiency:  # eq. 9-11, Table 2
      c01: 0.1623
      c1: 0.01772
      c2: -0.003692
      c02: 0.8429
      c3: -0.01835
      c4: 0.003707

    slack_tension:       # eq. 12, Table 3
      n: -0.05334
      a: -6.304e-7
      b: 7.267e-5
      c: -0.3734
      d: 144.1

    envelope:            # what the fit covered
      driving_teeth_min: 16
      driving_teeth_max: 18
      driven_teeth_min: 38
      driven_teeth_max: 45
      torque_min: 20.0
      speed_max: 1000.0

    continuation:        # behaviour outside the envelope (see README)
      power_threshold: 10.0
      efficiency_min: 0.5
      efficiency_max: 0.999
      slack_torque_floor: 1.0

    model:
      tension_efficiency_form: full      # or: reduced (k1 + k2 = 1)
      teeth_coefficient_form: separate   # or: shared (efficiency.a)
      efficiency_source: equation        # or: map
      efficiency_map_file: ""
      chordal_ripple: false

    limits:              # larger inputs are rejected as absurd
      max_speed: 3000.0
      max_torque: 5000.0
