from setuptools import find_packages, setup

PACKAGE = "chain_model_py"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["py.typed", "fmu_shim.c"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["numpy", "PyYAML", "scipy"],
    zip_safe=True,
    maintainer="chain_drive maintainers",
    maintainer_email="maintainers@chain-drive.org",
    description="Phenomenological efficiency and tension model of a roller-chain final drive.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": ["chain-model = chain_model_py.cli:main"]},
)
