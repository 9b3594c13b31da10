"""Telecommand authentication shared by the ground (signing) and the space segment (verifying).

A telecommand (racoon_msgs/Telecommand) is signed over a canonical byte encoding of (sequence,
time tag, command, arguments) with HMAC-SHA256 and a shared key; the relay holds no key. Keys live
in files named by a parameter, never in the repository: ``load_key`` reads one (hex or raw bytes,
at least 16 bytes) and refuses a file others can read; ``write_key`` makes one (mode 600).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import stat
import struct
from pathlib import Path

TAG_BYTES = 32
DOMAIN_SEPARATION = b"RACOON-TC-v1"


class TelecommandKeyError(ValueError):
    """A key file that cannot be used (missing, too short, readable by others)."""


def load_key(path: str | Path) -> bytes:
    path = Path(path)
    try:
        mode = path.stat().st_mode
        raw = path.read_bytes().strip()
    except OSError as error:
        raise TelecommandKeyError(f"cannot read the telecommand key file {path}: {error.strerror}") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise TelecommandKeyError(
            f"telecommand key file {path} is readable by others (mode {oct(mode & 0o777)}): chmod 600 it"
        )
    try:
        key = bytes.fromhex(raw.decode("ascii"))
    except (UnicodeDecodeError, ValueError):
        key = raw
    if len(key) < 16:
        raise TelecommandKeyError(f"telecommand key in {path} has {len(key)} bytes; at least 16 are needed")
    return key


def write_key(path: str | Path, key: bytes | None = None) -> bytes:
    """Create a key file (mode 600) with a fresh random key unless one is given."""
    key = os.urandom(32) if key is None else key
    path = Path(path)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as handle:
        handle.write(key.hex() + "\n")
    return key


def canonical_encoding(sequence: int, time_tag_ns: int, command: str, arguments: list[str]) -> bytes:
    """Length-prefixed fields, so that no two different telecommands encode the same."""
    parts = [DOMAIN_SEPARATION, struct.pack(">QQ", sequence, time_tag_ns)]
    for text in [command, *arguments]:
        data = text.encode("utf-8")
        parts.append(struct.pack(">I", len(data)) + data)
    parts.append(struct.pack(">I", len(arguments)))
    return b"".join(parts)


def sign(key: bytes, sequence: int, time_tag_ns: int, command: str, arguments: list[str]) -> bytes:
    return hmac.new(key, canonical_encoding(sequence, time_tag_ns, command, arguments), hashlib.sha256).digest()
