from glob import glob

from setuptools import find_packages, setup

package_name = "slip_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="SlipGuard developers",
    maintainer_email="dev@slipguard.org",
    description="slip_bag and slip_pipeline",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "slip_bag = slip_bringup.slip_bag:main",
            "slip_pipeline = slip_bringup.slip_pipeline:main",
            "slip_eval = slip_bringup.slip_eval:main",
        ],
    },
)
