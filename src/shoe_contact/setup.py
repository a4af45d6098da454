from setuptools import find_packages, setup

package_name = "shoe_contact"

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
    description="SlipGuard shoe-floor contact (seed ch. 2-3)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "shoe_ingest = shoe_contact.shoe_ingest:main",
            "contact_estimator = shoe_contact.contact_estimator:main",
        ],
    },
)
