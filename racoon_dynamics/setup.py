from setuptools import find_packages, setup

package_name = "racoon_dynamics"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml", "README.md"]),
        (f"share/{package_name}/urdf", ["urdf/servicer.urdf", "urdf/target.urdf"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="RACOON developers",
    maintainer_email="racoon-dev@example.org",
    description="RACOON free-floating multibody simulation of servicer, arm and tumbling target.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "dynamics = racoon_dynamics.node:main",
            "repro_crba_cost = racoon_dynamics.repro_crba_cost:main",
        ]
    },
)
