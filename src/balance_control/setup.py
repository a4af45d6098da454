from setuptools import find_packages, setup

package_name = "balance_control"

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
    description="SlipGuard balance recovery control and knee assist command (seed ch. 6)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "balance_controller = balance_control.balance_controller:main",
            "balance_control = balance_control.cli:main",
        ],
    },
)
