from glob import glob

from setuptools import find_packages, setup

PACKAGE = "cellworld_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")
         + glob("config/*.json")),
        (f"share/{PACKAGE}/config/scenes", glob("config/scenes/*.yaml")),
        (f"share/{PACKAGE}/msg_conventions", glob("msg_conventions/*")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="cellworld_ros developers",
    maintainer_email="dev@cellworld.invalid",
    description="A conservative 3D falling-sand world served to robotic agents over ROS 2.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "cellworld_node = cellworld_ros.ros.start:main",
            "cellworld_bench = cellworld_ros.tools.bench:main",
            "cellworld_picture = cellworld_ros.tools.picture:main",
            "cellworld = cellworld_ros.cli.main:main",
        ],
    },
)
