"""Independent check of a hoapimit MCAP recording with the Python `mcap` package.

Usage: check_mcap.py FILE EXPECTED_JSON
EXPECTED_JSON maps channel topic -> expected message count. Exit status 0 when the file
reads cleanly and matches; 1 with a message otherwise; 3 when the `mcap` package is missing.
"""

import json
import sys

try:
    from mcap.reader import make_reader
except ImportError:
    print("python package 'mcap' is not installed", file=sys.stderr)
    sys.exit(3)

FOXGLOVE = {
    "/tf": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
    "/robot/joint_states": "foxglove.JointStates",
    "/teacher/joint_states": "foxglove.JointStates",
}


def fail(msg):
    print(f"check_mcap: {msg}", file=sys.stderr)
    sys.exit(1)


def main():
    path, expected = sys.argv[1], json.loads(sys.argv[2])
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            fail("no summary section")
        channels = {c.topic: c for c in summary.channels.values()}
        for topic, schema_name in FOXGLOVE.items():
            ch = channels.get(topic) or fail(f"missing channel {topic}")
            schema = summary.schemas[ch.schema_id]
            if (schema.name, schema.encoding, ch.message_encoding) != (schema_name, "jsonschema", "json"):
                fail(f"{topic}: {schema.name} {schema.encoding} {ch.message_encoding}")
            json.loads(schema.data)
        counts = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.message_encoding == "json":
                body = json.loads(message.data)
                ts = body.get("timestamp") if channel.topic != "/tf" and channel.topic != "/scene" else None
                if channel.topic == "/tf":
                    ts = body["transforms"][0]["timestamp"]
                if channel.topic == "/scene":
                    ts = body["entities"][0]["timestamp"]
                if ts is None or ts["sec"] * 10**9 + ts["nsec"] != message.log_time:
                    fail(f"{channel.topic}: timestamp {ts} != log_time {message.log_time}")
            elif channel.message_encoding == "hoapimit.repr_c.v1":
                size = int(channel.metadata["hoapimit.payload_size"])
                if len(message.data) != size:
                    fail(f"{channel.topic}: {len(message.data)} bytes, expected {size}")
                if schema.name != json.loads(schema.data)["type_name"]:
                    fail(f"{channel.topic}: schema {schema.name}")
                capture = int.from_bytes(message.data[0:8], "little")
                if capture != message.log_time:
                    fail(f"{channel.topic}: capture time {capture} != log_time {message.log_time}")
        for topic, n in expected.items():
            if counts.get(topic, 0) != n:
                fail(f"{topic}: {counts.get(topic, 0)} messages, expected {n}")
    print(json.dumps(counts, sort_keys=True))


if __name__ == "__main__":
    main()
