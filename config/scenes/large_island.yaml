description: >
  The island at 512 x 512 x 512 cells (134 M cells, 51.2 m a side): the default scene's stone,
  sand, sea, lava pocket and steam vent, scaled up, for large-world runs.
size: [512, 512, 512]
voxel_size: 0.1
origin: [0.0, 0.0, 0.0]
seed: 42
fills:
  - terrain: {element: stone, base: 0.03, peak: 0.21, radius: 0.42, noise: 0.04, wavelength: 0.35, seed: 1}
  - terrain: {element: sand, base: 0.015, noise: 0.015, wavelength: 0.2, seed: 2, on_top: true}
  - box: {element: water, min: [0.0, 0.0, 0.0], max: [1.0, 1.0, 0.1]}
  - sphere: {element: lava, centre: [0.5, 0.5, 0.15], radius: 0.04, mode: replace}
  - box: {element: steam, min: [0.72, 0.2, 0.3], max: [0.76, 0.24, 0.34]}
