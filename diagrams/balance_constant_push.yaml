# Sect. IV-B: a constant push of 30 N to the left for 3 s; the robot stays
# standing and gives way compliantly.
robot: {name: sarcos_lower_body}
controller: {name: hid, formulation: decomposed}
disturbances:
  pushes:
    - {start_time: 1.0, duration: 3.0, force: 30.0, direction_deg: 90.0, body: pelvis, height: 0.0}
experiment: {duration: 5.0}
