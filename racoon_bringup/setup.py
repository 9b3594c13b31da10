from pathlib import Path

from setuptools import find_packages, setup

package_name = "racoon_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", ["config/dynamics.yaml", "config/obdh.yaml", "config/relay.yaml"]),
        (f"share/{package_name}/scenarios", sorted(str(p) for p in Path("scenarios").glob("*.yaml"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="RACOON developers",
    maintainer_email="racoon-dev@example.org",
    description="RACOON lab bringup, configuration, introspection tools, bag record and replay.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "topic = racoon_bringup.introspection:topic_main",
            "node = racoon_bringup.introspection:node_main",
            "record = racoon_bringup.recorder:main",
            "lab = racoon_bringup.lab:main",
            "campaign = racoon_bringup.campaign:main",
            "replay = racoon_bringup.replay:main",
            "space_agent = racoon_bringup.space_agent:main",
        ]
    },
)
