description: An empty closed box, for agents to build in.
size: [64, 64, 32]
voxel_size: 0.1
origin: [0.0, 0.0, 0.0]
seed: 0
fills: []
