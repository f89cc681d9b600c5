"""rospy client calls with wall-clock timeouts, that survive a server's restart.

rospy's ``ServiceProxy.__call__`` has no timeout and actionlib's waits count *simulated* time (which
stands still while the robot is idle), so every client call here runs against a wall-clock deadline and
fails with a :class:`CallError` that names the service and the reason.

A node that roslaunch respawns comes back with a new server address and none of the state its clients
gave it. A :class:`Service` with ``reconnect`` > 0 notices the dead connection, waits (wall clock) for
the service to be offered again, tells its owner through ``on_connect`` (which re-sends what the
restarted node lost) and calls again.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any, Callable, Optional

import rosgraph
import rospy
from rospy.impl.tcpros_base import TCPROSTransport

#: Wall seconds a call waits for a server that already did not come back once (its first wait was
#: ``reconnect``): a planner asks hundreds of queries, each may not wait that long again.
DOWN_RECHECK_S = 1.0
#: Wall seconds between looks at the master for a service not yet offered.
WAIT_PERIOD_S = 0.05


class CallError(RuntimeError):
    """A ROS call failed: the service/action is named in the message."""


class Service:
    """A service client with a wall-clock timeout, optionally persistent, reconnecting when its
    server restarts.

    :param name: service name (resolved in the node's namespace).
    :param srv_type: the generated service class.
    :param timeout: default wall seconds per call.
    :param persistent: keep the TCP connection (0.3 ms instead of 1.8 ms a call); a dead one is
        noticed at the next call.
    :param reconnect: wall seconds to wait for a server that went away to be offered again (a
        respawned node) before the failed call is made again; 0: a dead server fails the call.
        Once a wait was in vain, later calls wait only :data:`DOWN_RECHECK_S` until one works.
    :param retries: how many times a call is made again after its server went away.
    :param on_connect: called with the server's address (``rosrpc://host:port``) whenever a new
        connection is made, before the call: its owner compares it with the last one it saw and
        re-sends to a new server what the old one knew. It may call other services.
    """

    _pool = ThreadPoolExecutor(max_workers=4, thread_name_prefix="rosclient")

    def __init__(
        self,
        name: str,
        srv_type: Any,
        timeout: float = 10.0,
        persistent: bool = False,
        reconnect: float = 0.0,
        retries: int = 2,
        on_connect: Optional[Callable[[str], None]] = None,
    ):
        self.name = rospy.resolve_name(name)
        self.srv_type = srv_type
        self.timeout = timeout
        self.persistent = persistent
        self.reconnect = reconnect
        self.retries = retries
        self.on_connect = on_connect
        #: The address of the server of the current connection ("" before the first).
        self.server = ""
        #: How many times a failed call was made again (its server gone, then offered again).
        self.reconnections = 0
        self._proxy: Optional[rospy.ServiceProxy] = None
        self._lock = threading.Lock()
        #: The server went away and was not offered again within ``reconnect`` (until a call works).
        self._down = False

    def wait(self, timeout: float) -> None:
        """Wait for the service to be advertised (wall seconds).

        :raises CallError: not advertised in time.
        """
        # rospy's wait sleeps 0.3 s between tries: a node's start-up waits for several services,
        # one after the other, so look at the master more often until it names a server.
        deadline = time.monotonic() + timeout
        while not self.lookup() and time.monotonic() < deadline and not rospy.is_shutdown():
            time.sleep(WAIT_PERIOD_S)
        try:
            rospy.wait_for_service(self.name, timeout=max(deadline - time.monotonic(), 0.1))
        except rospy.ROSException:
            raise CallError(f"{self.name}: not available after {timeout:.0f} s") from None

    def connect(self) -> bool:
        """Open the persistent connection now rather than at the first call (a master lookup, a
        TCP connection and the header exchange: tens of milliseconds on a loaded machine, which
        the first call would otherwise spend). A service that cannot be reached now is left to the
        first call, which connects (or fails) as usual.

        :returns: whether a connection is open.
        """
        if not self.persistent:
            return False
        proxy = self._get()
        if getattr(proxy, "transport", None) is not None:
            return True
        try:
            # rospy has no public call for this: it connects a persistent proxy in its first call
            # only, and these are the same steps (rospy 1.15-1.16's ServiceProxy). A rospy whose
            # proxy differs gets no warm-up, not an error: the first call connects as usual.
            uri = proxy._get_service_uri(proxy.request_class())
            host, port = rospy.core.parse_rosrpc_uri(uri)
            transport = TCPROSTransport(proxy.protocol, proxy.resolved_name)
            transport.buff_size = proxy.buff_size
            transport.connect(host, port, uri)
        except (rospy.ServiceException, rospy.exceptions.TransportException, OSError):
            return False
        except (AttributeError, TypeError):  # another rospy's proxy
            return False
        proxy.transport = transport
        return True

    def lookup(self) -> str:
        """The server's address as the master has it now ("" when none offers the service)."""
        try:
            return str(rosgraph.Master(rospy.get_name()).lookupService(self.name))
        except (rosgraph.MasterError, OSError):
            return ""

    def _get(self) -> rospy.ServiceProxy:
        with self._lock:
            proxy, fresh = self._proxy, self._proxy is None
            if fresh:
                proxy = self._proxy = rospy.ServiceProxy(
                    self.name, self.srv_type, persistent=self.persistent
                )
        if fresh:
            self.server = self.lookup()
            if self.on_connect is not None and self.server:
                self.on_connect(self.server)
        return proxy

    def _drop(self) -> None:
        with self._lock:
            if self._proxy is not None:
                self._proxy.close()
            self._proxy = None

    def __call__(self, *args, **kwargs):
        """Call the service with the request's fields (all of them passed on, so a field named
        ``timeout`` is the request's, not the call's: the wall deadline is ``self.timeout``).

        :raises CallError: on time-out, a dead server that did not come back, or a transport error.
        """
        limit = self.timeout
        attempt = 0
        while True:
            proxy = self._get()
            server = self.server
            fut = self._pool.submit(proxy, *args, **kwargs)
            try:
                result = fut.result(timeout=limit)
                self._down = False
                return result
            except FutureTimeout:
                self._drop()
                raise CallError(f"{self.name}: no answer within {limit:.1f} s") from None
            except (rospy.ServiceException, rospy.exceptions.TransportException, OSError) as e:
                self._drop()
                error = f"{self.name}: {e}"
            attempt += 1
            if self.reconnect <= 0:
                # A persistent connection is re-opened once: the server may have restarted.
                if attempt > 1 or not self.persistent:
                    raise CallError(error) from None
                continue
            if attempt > self.retries:
                raise CallError(error) from None
            wait = min(self.reconnect, DOWN_RECHECK_S) if self._down else self.reconnect
            if not self._server_back(wait):
                self._down = True
                raise CallError(f"{error}; not offered again within {wait:.0f} s")
            if self.lookup() == server and attempt > 1:
                # The same server refused twice: the request's fault, not a restart.
                raise CallError(error) from None
            self.reconnections += 1

    def _server_back(self, wait: float) -> bool:
        """Wait (wall clock, ``wait`` s) until the service is offered and reachable again."""
        deadline = time.monotonic() + wait
        while not rospy.is_shutdown():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            try:
                # Connects to the address the master has: a killed node's stays until its new
                # instance registers, and refuses the connection meanwhile.
                rospy.wait_for_service(self.name, timeout=min(left, 1.0))
                return True
            except rospy.ROSException:
                continue
        return False


def wait_until(predicate, timeout: float, period: float = 0.002) -> bool:
    """Poll ``predicate`` until true or ``timeout`` wall seconds pass; returns its last value."""
    deadline = time.monotonic() + timeout
    while not rospy.is_shutdown():
        if predicate():
            return True
        if time.monotonic() > deadline:
            return False
        time.sleep(period)
    return False
