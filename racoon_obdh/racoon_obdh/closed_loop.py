"""The simulator and an on-board controller in one process, a control period at a time, no DDS.

What the dynamics and obdh nodes do over DDS in lockstep (docs/architecture.md §5). The controller
gets each period's readings as the obdh node's dispatch builds them: the encoders and the IMU of this
period, and the relative-navigation fix (with its time), the latch, the sun sensor and the contact skin
of the period before, which the dynamics publishes after the IMU, whose arrival completes a period on board. Its
command drives the dynamics' next period (racoon_dynamics.core: watchdog, grasp, 1-kHz physics with
contacts, sensors). The mission runner (racoon_bringup.runner) flies the whole OBDH on it; the
reproductions fly the thesis's controllers on references.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from racoon_dynamics.commands import CommandError, validate_command
from racoon_dynamics.core import DynamicsCore, PeriodResult
from racoon_dynamics.simulator import Simulator
from racoon_obdh.onboard import Command, Readings

Controller = Callable[[float, Readings], Command]


class TimeLimitError(RuntimeError):
    """``run_until``'s condition did not come within its simulated time."""


class ClosedLoop:
    """``controller(t, readings)`` on the dynamics' periods; ``on_period(result)`` after each, if given.
    ``camera_blocked`` (a fault to inject): the relative-navigation camera sees nothing while it is set."""

    def __init__(self, core: DynamicsCore, controller: Controller,
                 on_period: Callable[[PeriodResult], None] | None = None) -> None:  # fmt: skip
        self.core = core
        self.controller = controller
        self.on_period = on_period
        self.result: PeriodResult = core.initial_result
        self.latched = False  # the latch sensor published with ``result``
        self.previous: PeriodResult | None = None  # the period whose fix, latch and sun the controller reads now
        self.previous_latched = False
        self.camera_blocked = False
        self.saturated_periods = 0  # periods in which the dynamics clipped a joint torque

    @property
    def simulator(self) -> Simulator:
        return self.core.simulator

    @property
    def time(self) -> float:
        return self.core.simulator.time

    def readings(self) -> Readings:
        """What the obdh node's dispatch hands its computer this period (the module docstring)."""
        now, before = self.result, self.previous
        fix = None if before is None or self.camera_blocked else before.navigation
        return Readings(
            now.joints.position, now.joints.velocity, now.attitude.rotation, now.attitude.rate_body,
            None if fix is None else fix.pose_in_base, self.previous_latched,
            None if fix is None or before is None else before.time, None if before is None else before.sun_in_base,
            () if before is None else tuple(body for body, _ in before.felt),
        )  # fmt: skip

    def step(self) -> None:
        """One control period: the controller on this period's readings, then the dynamics' period."""
        command = self.controller(self.time, self.readings())
        core = self.core
        wrench = command.base_wrench
        try:  # as the dynamics node checks a JointCommand (names in the model's order)
            valid = validate_command(core.joint_names, command.joint_torque, command.gripper, wrench is not None,
                                     np.zeros(6) if wrench is None else wrench, core.joint_names,
                                     core.servicer.torque_limit, core.config.reject_ratio)  # fmt: skip
        except CommandError as error:
            core.reject_command(f"command rejected: {error}")
        else:
            core.receive_command(valid)
        self.previous, self.previous_latched = self.result, self.latched
        self.result, self.latched = self.core.advance_period(), self.core.simulator.attached
        self.saturated_periods += int(np.any(self.simulator.applied.saturated))
        if self.on_period is not None:
            self.on_period(self.result)

    def run_until(self, done: Callable[[], bool], limit_s: float) -> None:
        """Step until ``done()`` holds; TimeLimitError if it does not within ``limit_s`` simulated seconds."""
        end = self.time + limit_s
        while not done():
            if self.time >= end:
                raise TimeLimitError(f"not done within {limit_s} s (t = {self.time:.2f} s)")
            self.step()
