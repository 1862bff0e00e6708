"""Checks a Foxglove layout against a cemdem recording with the Python mcap libraries only:
every topic the layout's panels subscribe to is in the recording, every plotted message path
resolves to a number in its last message, and the 3-D panel's colour field is a field of the
point cloud. Prints a JSON summary: what was checked, and what is missing.

usage: python3 tests/foxglove_layout.py LAYOUT.json RECORDING.mcap
"""
import json
import re
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

layout = json.load(open(sys.argv[1]))
last = {}
with open(sys.argv[2], "rb") as f:
    for _, channel, _, decoded in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
        last[channel.topic] = decoded

checked, missing = [], []


def resolve(path):
    m = re.fullmatch(r"(/[\w/]+)\.(\w+)(?:\[(\d+)\])?", path)
    if not m:
        return f"{path}: not a /topic.field[index] path"
    topic, field, index = m.group(1), m.group(2), m.group(3)
    if topic not in last:
        return f"{path}: no topic {topic}"
    if not hasattr(last[topic], field):
        return f"{path}: {topic} has no field {field}"
    value = getattr(last[topic], field)
    if index is not None:
        if int(index) >= len(value):
            return f"{path}: {field} has {len(value)} entries"
        value = value[int(index)]
    if not isinstance(value, (int, float)):
        return f"{path}: {type(value).__name__} is not a number"
    return None


for panel, config in layout["configById"].items():
    kind = panel.split("!")[0]
    if kind == "Plot":
        for p in config["paths"]:
            checked.append(p["value"])
            if (err := resolve(p["value"])) is not None:
                missing.append(err)
    elif kind == "3D":
        for topic, settings in config["topics"].items():
            checked.append(topic)
            if topic not in last:
                missing.append(f"{panel}: no topic {topic}")
                continue
            names = [fl.name for fl in last[topic].fields]
            if settings.get("colorField") not in names:
                missing.append(f"{panel}: {topic} has no field {settings.get('colorField')} ({names})")
    elif kind == "RawMessages":
        checked.append(config["topicPath"])
        if config["topicPath"] not in last:
            missing.append(f"{panel}: no topic {config['topicPath']}")
print(json.dumps({"checked": checked, "missing": missing}))
