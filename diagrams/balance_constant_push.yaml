# Sect. IV-B: a constant push of 30 N to the left for 3 s; the robot stays
# standing and gives way compliantly.
robot: sarcos_lower_body
controller: hid
formulation: decomposed
duration: 5.0
pushes:
  - {start_time: 1.0, duration: 3.0, force: 30.0, direction_deg: 90.0, body: pelvis, height: 0.0}
