"""Tele-operation from the keyboard in a terminal: keys → ``sensor_msgs/Joy`` on ``/joy``.

The keyboard is one more Joy device: the ``mcc`` node turns ``/joy`` into signed teleop
telecommands with its dead man, rate and magnitude limits (``joy.py``), so there is one path from
the operator's hand to the robot. Axes follow the space-mouse mapping (``config/joy_spacemouse.yaml``:
0-2 tool x, y, z; 3-5 rotation about them)::

    w / s   +x / -x        i / k   +roll / -roll
    a / d   +y / -y        j / l   +pitch / -pitch
    r / f   +z / -z        u / o   +yaw / -yaw
    space   stop (all axes zero)           q   quit

A terminal sends no key releases, only repeats while a key is held (every ~33 ms after a first
delay of up to ~0.5 s): a pressed key deflects its axis fully for ``hold_s`` (0.6 s, past the
first repeat delay), and every repeat renews it. Releasing the key lets the axis fall to zero
``hold_s`` later; the mcc node then sends the zero twist.
"""

from __future__ import annotations

import argparse
import select
import sys
import termios
import time
import tty
from collections.abc import Sequence

KEYS: dict[str, tuple[int, float]] = {
    "w": (0, 1.0), "s": (0, -1.0), "a": (1, 1.0), "d": (1, -1.0), "r": (2, 1.0), "f": (2, -1.0),
    "i": (3, 1.0), "k": (3, -1.0), "j": (4, 1.0), "l": (4, -1.0), "u": (5, 1.0), "o": (5, -1.0),
}  # fmt: skip
N_AXES = 6


class KeyboardJoy:
    """The Joy axes the keys pressed so far mean at a given time."""

    def __init__(self, hold_s: float = 0.6) -> None:
        if hold_s <= 0:
            raise ValueError("hold_s must be > 0")
        self.hold_s = hold_s
        self.until = [0.0] * N_AXES  # per axis: deflected until this time
        self.value = [0.0] * N_AXES

    def press(self, key: str, now: float) -> bool:
        """Apply one key; False for a key that means nothing (it is ignored)."""
        if key == " ":
            self.until = [0.0] * N_AXES
            return True
        if key.lower() not in KEYS:
            return False
        axis, sign = KEYS[key.lower()]
        self.value[axis], self.until[axis] = sign, now + self.hold_s
        return True

    def axes(self, now: float) -> list[float]:
        return [v if now < t else 0.0 for v, t in zip(self.value, self.until, strict=True)]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate-hz", type=float, default=20.0, help="Joy messages per second")
    parser.add_argument("--hold-s", type=float, default=0.6)
    args, ros_args = parser.parse_known_args(argv)
    if not sys.stdin.isatty():
        print("keyboard: stdin is not a terminal; run it in one (./racoon exec racoon_mcc keyboard)", file=sys.stderr)
        return 2
    import rclpy  # noqa: PLC0415 (the key core above needs no ROS)
    from sensor_msgs.msg import Joy  # noqa: PLC0415

    from racoon_common.domains import segment_domain  # noqa: PLC0415

    rclpy.init(args=ros_args, domain_id=segment_domain("ground"))
    node = rclpy.create_node("keyboard")
    publisher = node.create_publisher(Joy, "/joy", 10)
    keyboard = KeyboardJoy(args.hold_s)
    print(__doc__.split("::", 1)[1].split("A terminal", 1)[0].rstrip() + "\n", flush=True)
    saved = termios.tcgetattr(sys.stdin)
    try:
        tty.setcbreak(sys.stdin.fileno())
        period = 1.0 / args.rate_hz
        while True:
            ready, _, _ = select.select([sys.stdin], [], [], period)
            now = time.monotonic()
            if ready:
                key = sys.stdin.read(1)
                if key in ("q", "\x03", ""):
                    break
                keyboard.press(key, now)
            publisher.publish(Joy(axes=keyboard.axes(now), buttons=[0, 0]))
    except KeyboardInterrupt:
        pass
    finally:
        publisher.publish(Joy(axes=[0.0] * N_AXES, buttons=[0, 0]))  # stop on the way out
        termios.tcsetattr(sys.stdin, termios.TCSADRAIN, saved)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
