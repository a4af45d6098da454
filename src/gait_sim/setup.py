from setuptools import find_packages, setup

package_name = "gait_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    package_data={"gait_sim": ["data/*.json"]},
    include_package_data=True,
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="SlipGuard developers",
    maintainer_email="dev@slipguard.org",
    description="SlipGuard physics-based walking-with-slip simulator (seed ch. 4)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "gait_sim = gait_sim.cli:main",
        ],
    },
)
