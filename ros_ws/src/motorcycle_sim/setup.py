from glob import glob

from setuptools import find_packages, setup

PACKAGE = "motorcycle_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        # params links to the repository's params/: one copy of every file.
        (f"share/{PACKAGE}/params", ["params/engine_sim.yaml", "params/vehicle_sim.yaml"]),
        # bags links to the repository's bags/: the rider of the lockstep launch.
        (f"share/{PACKAGE}/bags", glob("bags/closed_loop_launch*.mcap")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="chain_drive maintainers",
    maintainer_email="maintainers@chain-drive.org",
    description="Reference engine and motorcycle models around chain_drive's coupled mode.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "engine_sim = motorcycle_sim.engine_node:main",
            "vehicle_sim = motorcycle_sim.vehicle_node:main",
            "motorcycle-demo = motorcycle_sim.demo:main",
            "motorcycle-bag = motorcycle_sim.regression:main",
        ],
    },
)
