"""RPC file formats: one entry point for reading, three writers.

Readers live in :mod:`saropt.io.rpc_readers`, writers in :mod:`saropt.io.rpc_writers`;
Read any RPC file with :func:`read_rpc`.
"""

from saropt.io.rpc_readers import read_rpc, read_rpc_dict
from saropt.io.rpc_writers import write_geotiff_rpc, write_rpb, write_rpc_json

__all__ = ["read_rpc", "read_rpc_dict", "write_rpc_json", "write_rpb", "write_geotiff_rpc"]
