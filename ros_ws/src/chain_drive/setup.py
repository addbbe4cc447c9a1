from glob import glob

from setuptools import find_packages, setup

PACKAGE = "chain_drive"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        # params links to the repository's params/: one copy of every file.
        (f"share/{PACKAGE}/params", glob("params/*.yaml") + glob("params/*.csv")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="chain_drive maintainers",
    maintainer_email="maintainers@chain-drive.org",
    description="Real-time roller-chain final drive node for ROS 2.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "chain_drive_node = chain_drive.node:main",
            # Through entry.py, which catches Ctrl-C and SIGTERM before the imports.
            "chain-bag = chain_drive.entry:chain_bag",
            "chain-topic = chain_drive.entry:chain_topic",
            "chain-drive-demo = chain_drive.demo:main",
        ],
    },
)
