"""meshcat's server, with its web port on loopback only.

meshcat's own server (``meshcat.servers.zmqserver``) binds its ZeroMQ port
to 127.0.0.1 but its web port to every interface, so anyone on the network
could watch, and send to, a viewer that meshcat advertises at
http://127.0.0.1:7000. Run as ``python path/to/_meshcat_server.py``
(arguments as meshcat's; by path, so the server imports no underact);
:func:`underact.viz.playback.play` starts it.
"""

from __future__ import annotations

import functools

import tornado.web
from meshcat.servers import zmqserver

#: The only address the web server listens on.
LOOPBACK = "127.0.0.1"


def main() -> None:
    """meshcat's server ``main``, its web application made to listen on :data:`LOOPBACK`."""
    tornado.web.Application.listen = functools.partialmethod(tornado.web.Application.listen, address=LOOPBACK)
    zmqserver.main()


if __name__ == "__main__":
    main()
