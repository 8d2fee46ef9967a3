# Sect. IV-B: the biped balancing with the Table II hierarchy, pushed at the
# pelvis from behind (force forward) with 100 N for 0.1 s, as the paper's
# robot: hydraulic actuators under the Eq. 15 torque loop, realistic sensors
# and the leg-kinematics state estimator (schema: diagrams/scenario.py; each
# section one dataclass there).
robot:
  name: sarcos_lower_body
plant:   # Drake's MultibodyPlantConfig
  time_step: 0.001
  discrete_contact_approximation: sap
environment:
  friction: 0.8   # the ground's; with the soles' 1.0 the contact has 0.89 (the controller assumes 0.5)
# each choice is a tag (diagrams/choices.py): e.g. actuation: !IdealActuation {}
actuation: !HydraulicActuation {}       # the robot's <name>_hydraulics.yaml
estimator: !LegKinematicsEstimator {}   # or !PaperEstimator {}, !GroundTruthEstimator {}
sensors: !RealisticSensors {}           # or !IdealSensors {}
controller:
  name: hid
  formulation: decomposed
  period: 0.001
disturbances:
  pushes:
    - {start_time: 1.0, duration: 0.1, force: 100.0, direction_deg: 0.0, body: pelvis, height: 0.0}
experiment:
  duration: 4.0
  meshcat: true
