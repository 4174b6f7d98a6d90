#!/usr/bin/env python3
"""Checks that a crackrig recording decodes without crackrig's code.

Usage: check_mcap.py FILE.mcap

Reads the file with the reference Python readers (`pip install mcap
mcap-protobuf-support`): decodes every message of every channel from the
FileDescriptorSet embedded as the channel's schema, reads the metadata and
the attachments, and prints a JSON summary (message counts per topic,
metadata names, attachment names). Exits non-zero with a message if the file
does not read, a channel has no protobuf schema, any message fails to
decode, a log time is not the one the recording's layout gives (a probe
block at its last sample, every other message at its timestamp; publish
time equal to log time), or log times go back in file order.
"""

import json
import math
import sys

try:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory
except ImportError as e:  # pragma: no cover
    sys.exit(f"check_mcap.py needs `pip install mcap mcap-protobuf-support`: {e}")

EXPECTED_TOPICS = {
    "/rig/probes": "crackrig.v1.ProbeBlock",
    "/rig/keyphasor": "crackrig.v1.KeyphasorPulse",
    "/rig/revolution": "crackrig.v1.Revolution",
    "/truth/state": "crackrig.v1.TruthState",
    "/truth/crack": "crackrig.v1.TruthCrack",
}


def fail(message):
    print(f"check_mcap.py: {message}", file=sys.stderr)
    sys.exit(1)


def ns_from_s(s):
    """Run time in s to ns, rounded half away from zero as crackrig does."""
    x = s * 1e9
    r = math.floor(x)
    return int(r + 1 if x - r >= 0.5 else r)


def expected_log_time(topic, decoded, ts):
    if topic == "/rig/probes":
        last = decoded.first_sample + len(decoded.probe_a) - 1
        return ns_from_s(last / decoded.sample_rate_hz)
    return ts


def check(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        if summary is None:
            fail(f"{path}: no summary section (file incomplete?)")

        channels = {}
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            if schema is None or schema.encoding != "protobuf":
                fail(f"{path}: channel {channel.topic} has no protobuf schema")
            if channel.message_encoding != "protobuf":
                fail(f"{path}: channel {channel.topic} has message encoding "
                     f"{channel.message_encoding!r}, not 'protobuf'")
            expected = EXPECTED_TOPICS.get(channel.topic)
            if expected is not None and schema.name != expected:
                fail(f"{path}: channel {channel.topic} has schema {schema.name!r}, "
                     f"expected {expected!r}")
            channels[channel.topic] = schema.name
        missing = sorted(set(EXPECTED_TOPICS) - set(channels))
        if missing:
            fail(f"{path}: missing channels {missing}")

        counts = {topic: 0 for topic in channels}
        first_fields = {}
        latest = 0
        try:
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=False
            ):
                if decoded.DESCRIPTOR.full_name != schema.name:
                    fail(f"{path}: {channel.topic} message {message.sequence} decoded as "
                         f"{decoded.DESCRIPTOR.full_name}, schema says {schema.name}")
                if not decoded.HasField("timestamp"):
                    fail(f"{path}: {channel.topic} message {message.sequence} has no timestamp")
                ts = decoded.timestamp.seconds * 1_000_000_000 + decoded.timestamp.nanos
                want = expected_log_time(channel.topic, decoded, ts)
                if want != message.log_time or message.publish_time != message.log_time:
                    fail(f"{path}: {channel.topic} message {message.sequence}: timestamp "
                         f"{ts} ns, expected log time {want}, log time {message.log_time}, "
                         f"publish time {message.publish_time}")
                if message.log_time < latest:
                    fail(f"{path}: {channel.topic} message {message.sequence}: log time "
                         f"{message.log_time} is before {latest}, earlier in the file")
                latest = message.log_time
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if channel.topic not in first_fields:
                    first_fields[channel.topic] = sorted(
                        field.name for field, _ in decoded.ListFields()
                    )
        except Exception as e:  # any decode or framing error
            fail(f"{path}: decoding failed: {type(e).__name__}: {e}")

        stats = summary.statistics
        if stats is not None:
            for channel_id, n in stats.channel_message_counts.items():
                topic = summary.channels[channel_id].topic
                if counts.get(topic, 0) != n:
                    fail(f"{path}: {topic}: decoded {counts.get(topic, 0)} messages, "
                         f"statistics say {n}")

        metadata = [m.name for m in reader.iter_metadata()]
        attachments = [
            {"name": a.name, "media_type": a.media_type, "bytes": len(a.data)}
            for a in reader.iter_attachments()
        ]

    print(json.dumps(
        {
            "file": path,
            "messages": counts,
            "schemas": channels,
            "first_message_nonzero_fields": first_fields,
            "metadata": metadata,
            "attachments": attachments,
        },
        indent=2,
        sort_keys=True,
    ))


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        check(argv[1])
    except OSError as e:
        fail(f"{argv[1]}: {e}")
    except Exception as e:  # the readers' own errors: bad magic, bad records, ...
        fail(f"{argv[1]}: not a readable MCAP file: {type(e).__name__}: {e}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
