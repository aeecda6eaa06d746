"""Tiny PX4 logs written with pyulog's own writer (``ULog.write_ulog``), for the tests.

pyulog writes a ``ULog`` object back to a file but has no public way to build
one from arrays; :func:`write_ulog` fills an empty ``ULog`` the way its reader
does (a ``MessageFormat`` per topic, a subscription per topic instance, the
samples as packed little-endian records) and lets ``write_ulog`` do the rest.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
from pyulog import ULog

#: numpy dtype -> ULog field type.
ULOG_TYPES = {"uint64": "uint64_t", "uint32": "uint32_t", "int32": "int32_t",
              "uint8": "uint8_t", "float32": "float"}


def _format(name: str, fields: dict[str, np.ndarray]) -> bytes:
    """The ULog format definition ``name:type field;...`` of one topic."""
    parts = []
    for field, values in fields.items():
        kind = ULOG_TYPES[values.dtype.name]
        parts.append(f"{kind}[{values.shape[1]}] {field};" if values.ndim == 2
                     else f"{kind} {field};")
    return f"{name}:{''.join(parts)}".encode()


def write_ulog(path: Path, topics: dict[str, list[dict[str, np.ndarray]]],
               start_timestamp: int = 0) -> Path:
    """Write a ULog file with ``topics``: name -> one field dict per instance (multi_id).

    Each field dict maps a field name to an array of one of ``ULOG_TYPES``'
    dtypes, shape (N,) or (N, k) for an array field; ``timestamp`` (uint64, us)
    comes first. Instances of one topic share its fields.
    """
    ulog = ULog(None)
    ulog._file_version = 1
    ulog._start_timestamp = start_timestamp
    msg_id = 0
    for name, instances in topics.items():
        ulog._message_formats[name] = ULog.MessageFormat(_format(name, instances[0]), None)
        for multi_id, fields in enumerate(instances):
            subscription = ULog._MessageAddLogged(
                struct.pack("<BH", multi_id, msg_id) + name.encode(), None, ulog._message_formats)
            records = np.empty(len(fields["timestamp"]), dtype=subscription.dtype)
            for field in subscription.field_data:
                base, _, index = field.field_name.partition("[")
                column = fields[base]
                records[field.field_name] = column[:, int(index[:-1])] if index else column
            subscription.buffer = bytearray(records.tobytes())
            ulog._data_list.append(ULog.Data(subscription))
            msg_id += 1
    ulog.write_ulog(str(path))
    return path
