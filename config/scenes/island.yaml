description: >
  The default scene, after the paper's screenshots: a rolling island of stone under sand in a
  sea, a lava pocket under the summit, and a steam vent above the beach.
size: [128, 128, 64]
voxel_size: 0.1
origin: [0.0, 0.0, 0.0]
seed: 42
fills:
  - terrain: {element: stone, base: 0.06, peak: 0.42, radius: 0.42, noise: 0.08, wavelength: 0.35, seed: 1}
  - terrain: {element: sand, base: 0.03, noise: 0.03, wavelength: 0.2, seed: 2, on_top: true}
  - box: {element: water, min: [0.0, 0.0, 0.0], max: [1.0, 1.0, 0.2]}
  - sphere: {element: lava, centre: [0.5, 0.5, 0.3], radius: 0.08, mode: replace}
  - box: {element: steam, min: [0.72, 0.2, 0.55], max: [0.8, 0.28, 0.65]}
