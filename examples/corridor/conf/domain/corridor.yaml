# Corridor (docs/extending.md): a robot drives down a corridor past a walking, pausing human.
# θ: [start x, start y, goal x, goal y, speed, pause point, pause duration] of the human.
_target_: corridor_domain.CorridorDomain
name: corridor
label: Robot and human in a corridor
# search settings (DomainSettings): the rest (MAP-Elites' sigmas, the search archive, the
# downsample archive, objective_norm, reg_coeff) are derived from the domain's facts
x0: [8.0, 1.0, 2.0, 1.0, 1.0, 0.5, 2.0]   # the human walks towards the robot, pauses midway
theta_scale: range   # CMA-ES searches each θ entry in units of its nominal range
sigma0: 0.1          # a tenth of every range: 0.8 m of x, 0.15 m of y, 0.6 s of pause, ...
final_archive:
  dims: [36, 30]
  ranges: [[0.0, 180.0], [0.0, 0.6]]
# the simulation (CorridorSettings in corridor_domain.py)
length: 10.0
width: 2.0
robot_radius: 0.3
human_radius: 0.25
robot_start: [0.5, 1.0]
robot_goal: [9.5, 1.0]
robot_speed: 1.0
sense_distance: 1.5
slow_distance: 1.0
stop_distance: 0.2
margin: 0.4
steer_time: 0.5
human_x: [1.5, 9.5]
human_speed: [0.3, 1.5]
pause: [0.0, 6.0]
max_time: 20.0
dt: 0.1
