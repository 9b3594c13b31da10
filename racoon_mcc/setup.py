from setuptools import find_packages, setup

package_name = "racoon_mcc"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", ["config/joy_spacemouse.yaml", "config/joy_gamepad.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="RACOON developers",
    maintainer_email="racoon-dev@example.org",
    description="RACOON mission control: operator console, tele-operation and the Rerun dashboard.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "console = racoon_mcc.cli:main",
            "mcc = racoon_mcc.node:main",
            "dashboard = racoon_mcc.dashboard_node:main",
            "web_check = racoon_mcc.web_check:main",
            "keyboard = racoon_mcc.keyboard:main",
        ]
    },
)
