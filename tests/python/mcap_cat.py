#!/usr/bin/env python3
"""What the official MCAP CLI's `mcap cat --json` prints for a file, written
with the reference Python readers instead of crackrig's code.

Usage: mcap_cat.py FILE.mcap [--include-truth]

One JSON object a line in log-time order: `topic`, `sequence`, `log_time`
and `publish_time` in seconds with nine decimals (as the CLI's Go and Rust
versions write them), and `data`, the message in protobuf's canonical JSON
mapping (google.protobuf.json_format: lowerCamelCase names, fields at their
default left out, 64-bit integers as strings, Timestamps as RFC 3339).
Topics under /truth/ are left out unless --include-truth, as `crackrig cat`
does.
"""

import json
import sys

try:
    from google.protobuf.json_format import MessageToDict
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory
except ImportError as e:  # pragma: no cover
    sys.exit(f"mcap_cat.py needs `pip install mcap mcap-protobuf-support`: {e}")


def seconds(ns):
    return f"{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"


def main():
    path = sys.argv[1]
    truth = "--include-truth" in sys.argv[2:]
    out = sys.stdout
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, proto in reader.iter_decoded_messages(log_time_order=True):
            if channel.topic.startswith("/truth/") and not truth:
                continue
            data = json.dumps(MessageToDict(proto), separators=(",", ":"))
            out.write(
                '{"topic":%s,"sequence":%d,"log_time":%s,"publish_time":%s,"data":%s}\n'
                % (
                    json.dumps(channel.topic),
                    message.sequence,
                    seconds(message.log_time),
                    seconds(message.publish_time),
                    data,
                )
            )


if __name__ == "__main__":
    main()
