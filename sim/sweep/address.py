"""The check of a Ray cluster address (``kanegen sweep --address``), before any work.

Ray's ``ray.init`` takes ``auto`` (the cluster this machine belongs to), ``local``, a
cluster's ``HOST:PORT``, or a Ray client address ``ray://HOST:PORT``, which needs Ray's
client extra (``pip install "ray[client]"``, its gRPC). Anything else, and a client
address without that extra, is one line here instead of a traceback from inside Ray.
"""

from __future__ import annotations

import importlib.util
import re

__all__ = ["AddressError", "check_address"]

_HOST = re.compile(r"(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9]([A-Za-z0-9.-]{0,252}[A-Za-z0-9])?)")


class AddressError(ValueError):
    """A Ray address that cannot be used; the message says why and what to give."""


def _installed(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def check_address(address: str) -> str:
    """``address`` stripped if Ray can connect to it (its form; not that it answers)."""
    text = address.strip()
    if text in ("auto", "local"):
        return text
    scheme, found, rest = text.partition("://")
    if not found:
        scheme, rest = "", text
    elif scheme != "ray":
        raise AddressError(f"{address!r}: unknown scheme {scheme}://; give auto, HOST:PORT or "
                           "ray://HOST:PORT")
    host, colon, port = rest.rpartition(":")
    if not colon or not _HOST.fullmatch(host) or not port.isdigit() \
            or not 0 < int(port) < 65536:
        raise AddressError(f"{address!r}: expected auto, HOST:PORT or ray://HOST:PORT with a "
                           "port in 1..65535 (e.g. ray://head:10001)")
    if scheme == "ray" and _installed("ray") and not _installed("grpc"):
        raise AddressError(f"{address!r}: a Ray client address needs Ray's client extra, "
                           "which is not installed; pip install \"ray[client]\"")
    return text
