"""``param list | get NAME | set NAME VALUE``: the node's parameters over its parameter services.

VALUE is YAML (``60``, ``0.5``, ``surface``, ``[1, 2, 3]``); an integer given for a parameter
declared as a double (or an integer list for a double list) is sent as a double, as ``ros2 param
set`` users expect.
"""

from __future__ import annotations

import yaml

from .errors import CliError, refused
from .node_client import NodeClient, node_options


def register(commands) -> None:
    parent = node_options()
    param = commands.add_parser("param", help="list, get or set the node's parameters",
                                description="The node's parameters (like 'ros2 param').")
    verbs = param.add_subparsers(dest="verb", metavar="VERB", required=True)
    listing = verbs.add_parser("list", parents=[parent], help="every parameter with its value")
    listing.set_defaults(run=_list)
    get = verbs.add_parser("get", parents=[parent], help="one parameter's value")
    get.add_argument("name", metavar="NAME")
    get.set_defaults(run=_get)
    put = verbs.add_parser("set", parents=[parent], help="set a parameter (YAML value)")
    put.add_argument("name", metavar="NAME")
    put.add_argument("value", metavar="VALUE", help="YAML: 60, 0.5, surface, [1, 2]")
    put.set_defaults(run=_set)


def _values(node: NodeClient, names: list[str]) -> list:
    """The parameters' values. rclpy answers nothing at all when one of the names is not
    declared or has no value, so the names are then asked one by one (``None``: no value)."""
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python
    response = node.call("get_parameters", GetParameters, GetParameters.Request(names=names))
    if len(response.values) == len(names):
        return [parameter_value_to_python(v) for v in response.values]
    if len(names) == 1:
        raise CliError(f"node {node.node_name} has no parameter {names[0]} (or it has no value)")
    values = []
    for name in names:
        try:
            values.append(_values(node, [name])[0])
        except CliError:
            values.append(None)
    return values


def _list(args) -> int:
    from rcl_interfaces.srv import ListParameters
    with NodeClient(args) as node:
        names = sorted(node.call("list_parameters", ListParameters).result.names)
        values = _values(node, names) if names else []
    for name, value in zip(names, values):
        print(f"{name}: {'(not set)' if value is None else _show(value)}")
    return 0


def _get(args) -> int:
    with NodeClient(args) as node:
        print(_show(_values(node, [args.name])[0]))
    return 0


def _set(args) -> int:
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import DescribeParameters, SetParameters
    from rclpy.parameter import Parameter
    try:
        value = yaml.safe_load(args.value)
    except yaml.YAMLError as exc:
        raise CliError(f"VALUE {args.value!r} is not YAML: {exc}", code=2) from None
    with NodeClient(args) as node:
        described = node.call("describe_parameters", DescribeParameters,
                              DescribeParameters.Request(names=[args.name])).descriptors
        if described:
            value = _as_declared(value, described[0].type, args.value, ParameterType)
        try:
            message = Parameter(args.name, value=value).to_parameter_msg()
        except TypeError as exc:
            raise CliError(f"VALUE {args.value!r} is no parameter value: {exc}", code=2) from None
        response = node.call("set_parameters", SetParameters,
                             SetParameters.Request(parameters=[message]))
    result = response.results[0]
    if not result.successful:
        raise refused(result.reason)
    print(f"set {args.name} = {_show(value)}")
    return 0


def _as_declared(value, declared: int, text: str, types):
    """The YAML value in the declared type where the conversion loses nothing."""
    if declared == types.PARAMETER_DOUBLE and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if declared == types.PARAMETER_DOUBLE_ARRAY and isinstance(value, list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return [float(v) for v in value]
    if declared == types.PARAMETER_STRING and not isinstance(value, str):
        return text
    return value


def _show(value) -> str:
    from ..client import ros_literal
    return ros_literal(value, ", ")
