description: A flat sandbox on bedrock, for agents to dig in (examples/dig_and_pour.py).
size: [48, 48, 24]
voxel_size: 0.1
origin: [0.0, 0.0, 0.0]
seed: 5
fills:
  - box: {element: stone, min: [0.0, 0.0, 0.0], max: [1.0, 1.0, 0.12]}
  - box: {element: sand, min: [0.0, 0.0, 0.12], max: [1.0, 1.0, 0.4]}
