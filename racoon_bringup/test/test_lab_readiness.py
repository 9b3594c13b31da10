"""The lab's readiness on the readers' side (racoon_bringup.lab.unready_readers): time is released only once both
hops' telecommand readers report every writer matched, the lab's own among the ground's."""

from __future__ import annotations

from racoon_bringup.lab import unready_readers

RELAY = "[INFO] [1.0] [relay_ground]: reader /mcc/telecommand: {} of {} writers matched"
OBDH = "[INFO] [1.0] [obdh]: reader /obdh/telecommand: {} of {} writers matched"


def test_both_hops_must_report_every_writer_matched() -> None:
    logs = {"relay": "[INFO] [0.9] [relay]: relay up\n", "obdh": "[INFO] [0.9] [obdh]: obdh up\n"}
    assert unready_readers(logs, 2) == ["relay's reader of /mcc/telecommand", "obdh's reader of /obdh/telecommand"]
    logs["relay"] += RELAY.format(2, 2) + "\n"
    assert unready_readers(logs, 2) == ["obdh's reader of /obdh/telecommand"]
    logs["obdh"] += OBDH.format(0, 1) + "\n"  # the graph shows the relay's writer, the endpoint not matched yet
    assert unready_readers(logs, 2) == ["obdh's reader of /obdh/telecommand"]
    logs["obdh"] += OBDH.format(1, 1) + "\n"
    assert unready_readers(logs, 2) == []


def test_a_ground_writer_the_relay_has_not_matched_yet_keeps_time_held() -> None:
    """The lab sees three writers of /mcc/telecommand (its own, the mcc's, a console's); the relay's last report
    has matched the two it knew of: not ready until it reports the third."""
    logs = {"relay": RELAY.format(2, 2), "obdh": OBDH.format(1, 1)}
    assert unready_readers(logs, 3) == ["relay's reader of /mcc/telecommand"]
    logs["relay"] += "\n" + RELAY.format(3, 3)
    assert unready_readers(logs, 3) == []
    assert unready_readers({"obdh": OBDH.format(1, 1)}, 1) == ["relay's reader of /mcc/telecommand"]  # no log yet
