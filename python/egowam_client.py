"""Client of `egowam serve` (docs/serve.md), openpi's remote-inference wire format.

Needs only Debian's python3-websockets, python3-msgpack and python3-numpy (run it with
/usr/bin/python3). The server speaks openpi's protocol, so openpi_client's
WebsocketClientPolicy can talk to it too; this module is for robots without openpi.

    from egowam_client import Client
    with Client("127.0.0.1", 8000) as client:
        print(client.metadata["chunk_k"], client.metadata["action_layout"])
        reply = client.infer({
            "observation/ego": ego_rgb,                  # uint8 [H, W, 3]
            "observation/wrist_left": left_rgb,          # embodiments with wrist cameras
            "observation/wrist_right": right_rgb,
            "observation/proprio": proprio,              # float32 [proprio_dim]
        })
        actions = reply["actions"]                       # float32 [chunk_k, action_dim]
"""

import asyncio
import functools

import msgpack
import numpy as np
import websockets


def _websockets_major():
    return int(websockets.__version__.split(".")[0])


# NumPy arrays and scalars as openpi's msgpack_numpy writes them: bin marker keys, dtype.str.
def pack_array(obj):
    if isinstance(obj, (np.ndarray, np.generic)) and obj.dtype.kind in ("V", "O", "c"):
        raise ValueError(f"unsupported dtype: {obj.dtype}")
    if isinstance(obj, np.ndarray):
        obj = np.ascontiguousarray(obj)
        return {b"__ndarray__": True, b"data": obj.tobytes(), b"dtype": obj.dtype.str, b"shape": obj.shape}
    if isinstance(obj, np.generic):
        return {b"__npgeneric__": True, b"data": obj.item(), b"dtype": obj.dtype.str}
    return obj


def _get(obj, key):
    return obj[key] if key in obj else obj.get(key.decode())


def unpack_array(obj):
    if b"__ndarray__" in obj or "__ndarray__" in obj:
        return np.ndarray(buffer=_get(obj, b"data"), dtype=np.dtype(_get(obj, b"dtype")), shape=_get(obj, b"shape"))
    if b"__npgeneric__" in obj or "__npgeneric__" in obj:
        return np.dtype(_get(obj, b"dtype")).type(_get(obj, b"data"))
    return obj


packb = functools.partial(msgpack.packb, default=pack_array)
unpackb = functools.partial(msgpack.unpackb, object_hook=unpack_array)


class ServerError(RuntimeError):
    """The server's error reply (a text frame): the message names the key and what it expected."""


class Client:
    """A blocking client: one websocket, one request at a time."""

    def __init__(self, host="127.0.0.1", port=8000, api_key=None):
        self._ws = None
        self._loop = asyncio.new_event_loop()
        headers = {"Authorization": f"Api-Key {api_key}"} if api_key else None

        # Connected from inside the loop (websockets 10 binds to the running loop). No
        # keepalive pings: the loop runs only inside calls.
        # websockets 14 made its new client the default, which names the headers differently.
        header_key = "additional_headers" if _websockets_major() >= 14 else "extra_headers"

        async def connect():
            return await websockets.connect(f"ws://{host}:{port}", compression=None, max_size=None,
                                            ping_interval=None, **{header_key: headers})

        self._ws = self._run(connect())
        self.metadata = unpackb(self._run(self._ws.recv()))

    def _run(self, coroutine):
        return self._loop.run_until_complete(coroutine)

    def infer(self, obs: dict) -> dict:
        """Sends one observation; returns {"actions": float32 [k, d], "server_timing": {...}}."""
        reply = self.send_raw(packb(obs))
        if isinstance(reply, str):
            raise ServerError(reply)
        return unpackb(reply)

    def send_raw(self, message):
        """Sends bytes (a binary frame) or str (a text frame); returns the reply as sent."""
        self._run(self._ws.send(message))
        return self._run(self._ws.recv())

    # openpi_client.BasePolicy's names.
    def get_server_metadata(self) -> dict:
        return self.metadata

    def reset(self) -> None:
        pass

    def close(self):
        if self._ws is not None:
            self._run(self._ws.close())
            self._ws = None
        if not self._loop.is_closed():
            self._loop.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: nothing left to close cleanly
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
