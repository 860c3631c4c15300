"""The "Examples (hex)" table of docs/protocol.md, produced by the protocol code itself
(a test checks that the document holds exactly this table).

    python -m smartcup.hil.protocol_examples     prints the table (Markdown)
"""

from __future__ import annotations

import struct

from smartcup.hil import protocol as pr

#: (what, cmd, seq, payload)
EXAMPLES: list[tuple[str, int, int, bytes]] = [
    ("PING seq 1, empty", pr.CMD_PING, 1, b""),
    ("PING seq 2, \"hi\"", pr.CMD_PING, 2, b"hi"),
    ("its reply", pr.CMD_PING | pr.REPLY_FLAG, 2, b"hi"),
    ("INFO seq 3", pr.CMD_INFO, 3, b""),
    ("PREDICT seq 4, n=1, g=(-1000,-2000,-500,0)", pr.CMD_PREDICT, 4,
     bytes([1]) + struct.pack("<4i", -1000, -2000, -500, 0)),
    ("error BAD_CRC (framing, seq 0)", pr.CMD_ERROR, 0, bytes([pr.ERR_BAD_CRC, 0])),
    ("SET_THRESHOLDS seq 5, read", pr.CMD_SET_THRESHOLDS, 5, b""),
    ("SET_THRESHOLDS seq 6, contact 8000, seal 1500000", pr.CMD_SET_THRESHOLDS, 6,
     struct.pack("<2I", 8000, 1_500_000)),
    ("its reply", pr.CMD_SET_THRESHOLDS | pr.REPLY_FLAG, 6,
     struct.pack("<2I", 8000, 1_500_000)),
    ("error BAD_VALUE to SET_THRESHOLDS seq 7", pr.CMD_ERROR, 7,
     bytes([pr.ERR_BAD_VALUE, pr.CMD_SET_THRESHOLDS])),
]


def _hex(b: bytes) -> str:
    return " ".join(f"{x:02x}" for x in b)


def examples_table() -> str:
    lines = ["| what | raw frame | bytes on the wire |", "|---|---|---|"]
    for what, cmd, seq, payload in EXAMPLES:
        lines.append(f"| {what} | `{_hex(pr.raw_frame(cmd, seq, payload))}` | "
                     f"`{_hex(pr.encode_frame(cmd, seq, payload))}` |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(examples_table(), end="")
