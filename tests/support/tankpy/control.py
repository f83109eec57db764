"""tankd's control socket: a request as one JSON line, one JSON line back (docs/protocols.md, Control socket)."""
import json
import socket

from .errors import Failed


def request(socket_path, req, timeout_s=5.0):
    """The reply to `req`, whatever it says."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(timeout_s)
        s.connect(str(socket_path))
        s.sendall((json.dumps(req) + "\n").encode())
        buf = b""
        while not buf.endswith(b"\n"):
            chunk = s.recv(65536)
            if not chunk:
                break
            buf += chunk
    return json.loads(buf)


def command(socket_path, req, timeout_s=5.0):
    """The reply to `req`; Failed when tankd refuses it ("ok": false)."""
    reply = request(socket_path, req, timeout_s)
    if not reply.get("ok"):
        raise Failed(f"tankd refused {req}: {reply}")
    return reply
