from setuptools import find_packages, setup

package_name = "rokad_driver"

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
    description="SlipGuard ROKAD CAN protocol, safe driver and simulated device (seed ch. 6.6-6.7)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "rokad_driver = rokad_driver.driver_node:main",
            "rokad_sim = rokad_driver.sim_node:main",
            "rokad_mock = rokad_driver.mock_pair:main",
            "rokad_dbc_doc = rokad_driver.core.dbc_doc:main",
        ],
    },
)
