from setuptools import find_packages, setup

package_name = "racoon_obdh"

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
    description="RACOON on-board data handling: AMM state machine, path planning and NMPC.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "obdh = racoon_obdh.node:main",
            "amm_diagram = racoon_obdh.amm:main",
            "repro_str_dls_single = racoon_obdh.planning.repro_str_dls:main_single",
            "repro_str_dls_two_tasks = racoon_obdh.planning.repro_str_dls:main_two_tasks",
            "repro_str_dls_high_gain = racoon_obdh.planning.repro_str_dls:main_high_gain",
            "repro_collision_10r = racoon_obdh.planning.repro_collision_10r:main",
            "repro_unfold_rmac_nmpc = racoon_obdh.control.repro_unfold:main",
            "repro_ring_obstacles = racoon_obdh.control.repro_tracking:ring_main",
            "repro_line_singularity = racoon_obdh.control.repro_tracking:line_main",
        ]
    },
)
