from setuptools import find_packages, setup

package_name = "slip_detection"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="SlipGuard developers",
    maintainer_email="dev@slipguard.org",
    description="SlipGuard IMU slip detection (seed ch. 5)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "imu_ingest = slip_detection.imu_ingest:main",
            "slip_detector = slip_detection.slip_detector:main",
            "slip_calibrate = slip_detection.slip_calibrate:main",
        ],
    },
)
