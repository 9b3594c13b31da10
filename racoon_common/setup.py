from setuptools import find_packages, setup

package_name = "racoon_common"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="RACOON developers",
    maintainer_email="racoon-dev@example.org",
    description="Shared by every RACOON node: QoS profiles, DDS domain ids, node runners, conversions, TC signing.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)
