# Default parameters of the cellworld node (./dev run passes this file).
cellworld:
  ros__parameters:
    scene: island
    frame_id: world
    step_rate_hz: 20.0
    step_period_s: 0.05
    start_paused: false
    points_rate_hz: 5.0
    points_mode: auto
    markers_rate_hz: 1.0
    markers_max_voxels: 300000
    max_edit_cells: 1000000
    max_steps_per_call: 1000
    # the live view (Foxglove WebSocket; docs/live_view.md) and the /clicked_point brush
    live_view_host: 127.0.0.1
    live_view_port: 8765
    brush_element: sand
    brush_radius: 0.3
