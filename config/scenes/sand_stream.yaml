description: A small world with a block of sand in mid-air over a floor of stone (tests, demos).
size: [32, 32, 24]
voxel_size: 0.05
origin: [0.0, 0.0, 0.0]
seed: 3
fills:
  - box: {element: stone, min: [0.0, 0.0, 0.0], max: [1.0, 1.0, 0.05]}
  - box: {element: sand, min: [0.4, 0.4, 0.6], max: [0.6, 0.6, 0.9]}
  - box: {element: water, min: [0.05, 0.05, 0.3], max: [0.3, 0.3, 0.5]}
  - box: {element: steam, min: [0.7, 0.7, 0.7], max: [0.8, 0.8, 0.8]}
