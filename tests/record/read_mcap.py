#!/usr/bin/env python3
"""An independent reader of Flotilla recordings: the Python `mcap` package and `jsonschema`.

usage: read_mcap.py complete|recover FILE [FOXGLOVE_REFERENCE_DIR]
       read_mcap.py dump FILE TOPIC   (every message of TOPIC, as a JSON list)

`complete` reads a finished file through its summary (seeking reader); `recover` streams a file
that may end mid-record (a killed recorder) and keeps every message of its complete chunks.
Every message is validated against its channel's JSON schema; with a reference folder, each
Foxglove schema in the file must match Foxglove's published one (descriptions aside) and every
Foxglove message must validate against the published schema too. Prints one JSON object.
"""

import json
import os
import sys

import jsonschema
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

IGNORED = {"description", "$comment"}


def shape(schema):
    """The parts of a JSON schema that say what a message is: everything but prose."""
    if isinstance(schema, dict):
        return {k: shape(v) for k, v in schema.items() if k not in IGNORED}
    if isinstance(schema, list):
        return [shape(v) for v in schema]
    return schema


class Checker:
    def __init__(self, reference_dir):
        self.validators = {}
        self.references = {}
        self.counts = {}
        self.schemas = {}
        self.errors = []
        self.foxglove_mismatches = []
        if reference_dir:
            for name in os.listdir(reference_dir):
                if name.endswith(".json"):
                    with open(os.path.join(reference_dir, name)) as f:
                        ref = json.load(f)
                    self.references[ref["title"]] = ref

    def message(self, schema, channel, data):
        key = (schema.id, schema.name)
        if key not in self.validators:
            parsed = json.loads(schema.data)
            jsonschema.Draft202012Validator.check_schema(parsed)
            self.validators[key] = jsonschema.Draft202012Validator(parsed)
            self.schemas[channel.topic] = schema.name
            if schema.name in self.references:
                if shape(parsed) != shape(self.references[schema.name]):
                    self.foxglove_mismatches.append(schema.name)
        value = json.loads(data)
        for error in self.validators[key].iter_errors(value):
            if len(self.errors) < 5:
                self.errors.append(f"{channel.topic}: {error.message} at {list(error.path)}")
        if schema.name in self.references:
            ref = jsonschema.Draft202012Validator(self.references[schema.name])
            for error in ref.iter_errors(value):
                if len(self.errors) < 5:
                    self.errors.append(f"{channel.topic} (published schema): {error.message}")
        self.counts[channel.topic] = self.counts.get(channel.topic, 0) + 1

    def report(self, **extra):
        out = {
            "messages": sum(self.counts.values()),
            "topics": self.counts,
            "schemas": self.schemas,
            "errors": self.errors,
            "foxglove_mismatches": self.foxglove_mismatches,
            "foxglove_checked": sorted(n for n in self.references if n in self.schemas.values()),
        }
        out.update(extra)
        print(json.dumps(out))


def complete(path, checker):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        times = []
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            checker.message(schema, channel, message.data)
            times.append(message.log_time)
        compressions = sorted({c.compression for c in summary.chunk_indexes}) if summary else []
        checker.report(
            summary=summary is not None,
            chunks=len(summary.chunk_indexes) if summary else 0,
            compressions=compressions,
            metadata=metadata,
            log_time_span_s=(max(times) - min(times)) / 1e9 if times else None,
        )


def recover(path, checker):
    schemas, channels = {}, {}
    truncated = None
    metadata = {}
    try:
        with open(path, "rb") as f:
            for record in StreamReader(f, emit_chunks=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Message):
                    channel = channels[record.channel_id]
                    checker.message(schemas[channel.schema_id], channel, record.data)
    except (McapError, EOFError, ValueError, OSError) as e:
        truncated = f"{type(e).__name__}: {e}"
    checker.report(truncated=truncated, metadata=metadata)


def dump(path, topic):
    with open(path, "rb") as f:
        reader = make_reader(f)
        messages = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=[topic])]
    print(json.dumps(messages))


def main():
    mode, path = sys.argv[1], sys.argv[2]
    if mode == "dump":
        dump(path, sys.argv[3])
        return
    checker = Checker(sys.argv[3] if len(sys.argv) > 3 else None)
    {"complete": complete, "recover": recover}[mode](path, checker)


if __name__ == "__main__":
    main()
