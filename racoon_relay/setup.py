from setuptools import find_packages, setup

package_name = "racoon_relay"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", ["config/topics.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="RACOON developers",
    maintainer_email="racoon-dev@example.org",
    description="RACOON TM/TC relay through a simulated GEO satellite between the ground and space DDS domains.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["relay = racoon_relay.node:main"]},
)
