"""``export SNAPSHOT -o FILE`` and ``export --live -o FILE``: the world for other tools.

Through Open3D: ``.ply`` or ``.pcd``, a coloured point cloud of the voxel centres; ``.obj`` or
``.gltf``, a mesh of the exposed voxel faces (a face on vacuum or on the world's boundary), each
face in its element's colour. (Open3D 0.20's ``.glb`` files do not load back, so ``.glb`` is
not offered.) ``--live`` takes the running node's world from ``~/points`` and ``~/world_info``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import CliError

CLOUDS = (".ply", ".pcd")
MESHES = (".obj", ".gltf")

# The corners of a face across axis a, in (b, c) = the next two axes cyclically, counter-
# clockwise seen from outside: on the + side the normal is e_b x e_c = e_a.
_CORNERS = {+1: np.array([[0, 0], [1, 0], [1, 1], [0, 1]]),
            -1: np.array([[0, 0], [0, 1], [1, 1], [1, 0]])}


def register(commands) -> None:
    from .node_client import node_options
    export = commands.add_parser(
        "export", parents=[node_options()], help="write the world as a point cloud or a mesh",
        description="Write a snapshot (or, with --live, the running node's world) as a "
        f"coloured point cloud ({', '.join(CLOUDS)}) or a mesh of the exposed faces "
        f"({', '.join(MESHES)}), for MeshLab, CloudCompare or Blender.")
    export.add_argument("snapshot", nargs="?", metavar="SNAPSHOT",
                        help="a snapshot file, or a name in --worlds-dir")
    export.add_argument("-o", "--output", required=True, type=Path, metavar="FILE",
                        help=f"the file to write: {', '.join(CLOUDS + MESHES)}")
    export.add_argument("--live", action="store_true", help="the running node's world")
    export.add_argument("--worlds-dir", type=Path, metavar="DIR",
                        help="where snapshot names are looked up (default $ROS_HOME/cellworld/"
                        "worlds)")
    export.add_argument("--force", action="store_true", help="replace FILE if it exists")
    export.set_defaults(run=lambda args: _run(export, args))


def exposed_faces(grid: np.ndarray) -> list[tuple[int, int, np.ndarray]]:
    """(axis, side, cells) of every exposed face: a voxel's face on vacuum or on the boundary."""
    solid = grid != 0
    padded = np.pad(solid, 1, constant_values=False)
    inner = (slice(1, -1),) * 3
    faces = []
    for axis in range(3):
        for side in (+1, -1):
            neighbour = np.roll(padded, -side, axis=axis)[inner]
            faces.append((axis, side, np.argwhere(solid & ~neighbour)))
    return faces


def face_mesh(grid: np.ndarray, origin, voxel_size: float, colors: np.ndarray):
    """Vertices (n, 3) metres, triangles (m, 3), vertex colours (n, 3) 0..1 of the faces."""
    vertices, colours = [], []
    for axis, side, cells in exposed_faces(grid):
        b, c = (axis + 1) % 3, (axis + 2) % 3
        corners = np.zeros((4, 3))
        corners[:, axis] = 1 if side > 0 else 0
        corners[:, b], corners[:, c] = _CORNERS[side][:, 0], _CORNERS[side][:, 1]
        vertices.append((cells[:, None, :] + corners[None]).reshape(-1, 3))
        rgb = colors[grid[tuple(cells.T)]] / 255.0
        colours.append(np.repeat(rgb, 4, axis=0))
    points = np.concatenate(vertices) * voxel_size + np.asarray(origin, dtype=np.float64)
    quads = np.arange(len(points)).reshape(-1, 4)
    triangles = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    return points, triangles, np.concatenate(colours)


def voxel_cloud(grid: np.ndarray, origin, voxel_size: float, colors: np.ndarray):
    """Voxel centres (n, 3) metres and colours (n, 3) 0..1 of every non-vacuum voxel."""
    cells = np.argwhere(grid != 0)
    centres = (cells + 0.5) * voxel_size + np.asarray(origin, dtype=np.float64)
    return centres, colors[grid[tuple(cells.T)]] / 255.0


def write(path: Path, grid: np.ndarray, origin, voxel_size: float, colors: np.ndarray) -> str:
    """Write the world to ``path`` (its suffix picks the format); a summary line."""
    import open3d as o3d
    suffix = path.suffix.lower()
    if suffix in CLOUDS:
        centres, rgb = voxel_cloud(grid, origin, voxel_size, colors)
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centres))
        cloud.colors = o3d.utility.Vector3dVector(rgb)
        ok, what = o3d.io.write_point_cloud(str(path), cloud), f"{len(centres)} voxels"
    else:
        vertices, triangles, rgb = face_mesh(grid, origin, voxel_size, colors)
        mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(vertices),
                                         o3d.utility.Vector3iVector(triangles.astype(np.int32)))
        mesh.vertex_colors = o3d.utility.Vector3dVector(rgb)
        ok = o3d.io.write_triangle_mesh(str(path), mesh, write_vertex_colors=True)
        what = f"{len(triangles) // 2} exposed faces ({len(triangles)} triangles)"
    if not ok:
        raise CliError(f"Open3D could not write {path}")
    return f"wrote {path}: {what}"


def _snapshot_world(args):
    from ..core import load_snapshot
    from ..core.errors import SnapshotError
    from ..ros.parameters import default_worlds_dir
    path = Path(args.snapshot)
    if not path.is_file():
        folder = args.worlds_dir or default_worlds_dir()
        named = folder / f"{args.snapshot}.npz"
        if not named.is_file():
            raise CliError(f"no snapshot {args.snapshot!r}: neither a file nor a name in {folder}")
        path = named
    try:
        world, table, _ = load_snapshot(path)
    except SnapshotError as exc:
        raise CliError(str(exc)) from None
    return world.grid, world.origin, world.voxel_size, table.colors


def _live_world(args):
    import yaml
    from sensor_msgs.msg import PointCloud2
    from std_msgs.msg import String

    from ..render.cloud import decode_points
    from .node_client import NodeClient
    with NodeClient(args) as node:
        infos = node.subscribe(node.name("world_info"), String)
        clouds = node.subscribe(node.name("points"), PointCloud2)
        info = yaml.safe_load(node.first(infos, node.name("world_info")).data)
        cloud = node.first(clouds, node.name("points"))
    points = decode_points(np.frombuffer(bytes(cloud.data), np.uint8))
    origin, size = np.asarray(info["origin"], dtype=np.float64), float(info["voxel_size"])
    xyz = np.stack([points["x"], points["y"], points["z"]], axis=1).astype(np.float64)
    cells = np.floor((xyz - origin) / size).astype(np.int64)
    grid = np.zeros(tuple(info["world_size"]), dtype=np.uint8)
    grid[tuple(cells.T)] = points["element"]
    colors = np.zeros((256, 3), dtype=np.uint8)
    for element in info["elements"]:
        colors[element["id"]] = element["color"]
    return grid, tuple(origin), size, colors


def _run(parser, args) -> int:
    if args.live == bool(args.snapshot):
        parser.error("give a SNAPSHOT or --live (one of them)")
    suffix = args.output.suffix.lower()
    if suffix not in CLOUDS + MESHES:
        parser.error(f"-o {args.output}: the file must end in one of "
                     f"{', '.join(CLOUDS + MESHES)}")
    if args.output.exists() and not args.force:
        raise CliError(f"{args.output} exists already; not overwriting (--force replaces it)")
    grid, origin, voxel_size, colors = _live_world(args) if args.live else _snapshot_world(args)
    print(write(args.output, grid, origin, voxel_size, np.asarray(colors)))
    return 0
