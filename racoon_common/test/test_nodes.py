"""run_node / run_bridge: a bad configuration ends the process with its reason; the heap is set up first."""

from __future__ import annotations

import pytest
from rclpy.node import Node

from racoon_common import nodes
from racoon_common.domains import lease_domain_pair


def refuse(*_nodes: Node) -> Node:
    raise ValueError("parameter speed must be > 0")


@pytest.fixture
def heap_setups(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    calls: list[str] = []
    monkeypatch.setattr(nodes, "fix_mmap_threshold", lambda: calls.append("fixed") or True)
    return calls


@pytest.mark.parametrize("runner", ["node", "bridge"])
def test_a_bad_configuration_exits_with_its_reason_and_the_heap_was_fixed_first(
    runner: str, heap_setups: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    with lease_domain_pair() as lease:
        for name, value in lease.environment().items():
            monkeypatch.setenv(name, value)
        if runner == "node":
            code = nodes.run_node(refuse, "probe", "space", [])
        else:
            code = nodes.run_bridge(refuse, "probe", [])
    assert code == nodes.EXIT_BAD_CONFIGURATION
    assert "probe: bad configuration: parameter speed must be > 0" in capsys.readouterr().err
    assert heap_setups == ["fixed"]
