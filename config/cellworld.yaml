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
    agent_cmd_timeout_s: 0.5
    # the cameras: main frames the whole world; scout_eye rides on the agent scout
    cameras: [main, scout_eye]
    cameras.scout_eye.mount: scout
    cameras.scout_eye.width: 160
    cameras.scout_eye.height: 120
    cameras.scout_eye.fov_deg: 90.0
    # one agent on the island's western slope, facing the summit (msg_conventions/agents.md);
    # drive it with ~/agents/scout/cmd_vel
    agents: [scout]
    agents.scout.position: [4.05, 6.45, 2.6]
    agents.scout.yaw: 0.0
    agents.scout.size: [1, 1, 2]
    agents.scout.capacity: 1000
