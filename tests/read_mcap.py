"""Decodes every channel of a cemdem recording with the Python mcap libraries only (no
cemdem code), and prints a JSON summary for tests/recording.rs to compare."""
import json
import struct
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

summary = {"topics": {}, "last": {}, "attachments": [], "metadata": {}}
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, decoded in reader.iter_decoded_messages():
        summary["topics"][channel.topic] = summary["topics"].get(channel.topic, 0) + 1
        if channel.topic == "/particles":
            fields = {fl.name: fl.offset for fl in decoded.fields}
            stride = decoded.point_stride
            data = decoded.data
            n = len(data) // stride
            xs = [struct.unpack_from("<d", data, i * stride + fields["x"])[0] for i in range(n)]
            vz = [struct.unpack_from("<d", data, i * stride + fields["vz"])[0] for i in range(n)]
            summary["last"]["particles"] = n
            summary["last"]["x"] = xs
            summary["last"]["vz"] = vz
            summary["last"]["log_time"] = message.log_time
        elif channel.topic == "/contacts":
            summary["last"]["contacts"] = len(decoded.a)
            summary["last"]["gap_m"] = list(decoded.gap_m)
            summary["last"]["step"] = decoded.step
        elif channel.topic == "/events":
            summary["last"]["event"] = decoded.kind
    f.seek(0)
    reader = make_reader(f)
    for att in reader.iter_attachments():
        summary["attachments"].append({"name": att.name, "media_type": att.media_type, "text": att.data.decode()})
    for meta in reader.iter_metadata():
        summary["metadata"][meta.name] = dict(meta.metadata)
print(json.dumps(summary))
