"""Serializes the project's custom messages with Eclipse Cyclone DDS, an independent CDR
implementation, from their .msg definitions: reads `msg/NAME.msg`, builds the IDL struct
at run time, fills it with the JSON object on stdin (field names as in the .msg), and
prints the CDR payload (without the 4-byte encapsulation header) in hex.

Usage: python cdr_reference.py msg/SnapEvent.msg < values.json
"""
import json
import sys
from dataclasses import dataclass, make_dataclass

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32
    nanosec: t.uint32


TYPES = {
    "float64": t.float64,
    "float32": t.float32,
    "int32": t.int32,
    "uint32": t.uint32,
    "int64": t.int64,
    "uint64": t.uint64,
    "bool": bool,
    "string": str,
    "string[]": t.sequence[str],
    "float64[]": t.sequence[t.float64],
    "builtin_interfaces/Time": Time,
}


def fields(path):
    out = []
    for line in open(path):
        line = line.split("#")[0].strip()
        if line:
            kind, name = line.split()[:2]
            out.append((name, TYPES[kind]))
    return out


def main():
    path = sys.argv[1]
    name = path.rsplit("/", 1)[-1].removesuffix(".msg")
    spec = fields(path)
    cls = make_dataclass(name, spec, bases=(IdlStruct,))
    values = json.load(sys.stdin)
    args = {}
    for field, kind in spec:
        v = values[field]
        args[field] = Time(v["sec"], v["nanosec"]) if kind is Time else v
    data = cls(**args).serialize()
    print(data[4:].hex())


main()
