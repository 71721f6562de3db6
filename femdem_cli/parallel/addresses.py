"""Dask scheduler addresses: what one looks like, checked without dask (the config checks an
address when it is read; the client again before it connects). Standard library only."""

from __future__ import annotations

ADDRESS_SCHEMES = ("tcp", "tls", "ucx")


def address_parts(address: str) -> tuple[str, str, int]:
    """(scheme, host, port) of a dask scheduler address (``tcp://10.0.0.1:8786``,
    ``10.0.0.1:8786``, ``tls://[::1]:8786``); ValueError saying what is wrong."""
    from urllib.parse import urlsplit

    text = address.strip()
    scheme, sep, _ = text.partition("://")
    if not sep:
        scheme, text = "tcp", f"tcp://{text}"
    if scheme not in ADDRESS_SCHEMES:
        extra = (": inproc:// is a scheduler inside one process, not one a run connects to"
                 if scheme == "inproc" else "")
        raise ValueError(f"{address!r}: the scheme {scheme!r} is not one of "
                         f"{', '.join(s + '://' for s in ADDRESS_SCHEMES)}{extra}")
    try:
        parts = urlsplit(text)
        host, port = parts.hostname, parts.port
    except ValueError as exc:  # "Invalid IPv6 URL", "Port out of range 0-65535"
        raise ValueError(f"{address!r} is not a scheduler address ({exc}); give "
                         "tcp://HOST:PORT, e.g. tcp://10.0.0.1:8786") from None
    if not host or port is None or parts.path not in ("", "/") or parts.query:
        raise ValueError(f"{address!r} is not host:port (e.g. tcp://10.0.0.1:8786)")
    return scheme, host, port
