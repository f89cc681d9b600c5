"""rospy client calls with wall-clock timeouts.

rospy's ``ServiceProxy.__call__`` has no timeout and actionlib's waits count *simulated* time (which
stands still while the robot is idle), so every client call here runs against a wall-clock deadline and
fails with a :class:`CallError` that names the service and the reason.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any, Optional

import rospy


class CallError(RuntimeError):
    """A ROS call failed: the service/action is named in the message."""


class Service:
    """A service client with a wall-clock timeout, optionally persistent (reconnects on failure).

    :param name: service name (resolved in the node's namespace).
    :param srv_type: the generated service class.
    :param timeout: default wall seconds per call.
    :param persistent: keep the TCP connection (0.3 ms instead of 1.8 ms a call); it is re-opened
        when the server restarts.
    """

    _pool = ThreadPoolExecutor(max_workers=4, thread_name_prefix="rosclient")

    def __init__(self, name: str, srv_type: Any, timeout: float = 10.0, persistent: bool = False):
        self.name = rospy.resolve_name(name)
        self.srv_type = srv_type
        self.timeout = timeout
        self.persistent = persistent
        self._proxy: Optional[rospy.ServiceProxy] = None
        self._lock = threading.Lock()

    def wait(self, timeout: float) -> None:
        """Wait for the service to be advertised (wall seconds).

        :raises CallError: not advertised in time.
        """
        try:
            rospy.wait_for_service(self.name, timeout=timeout)
        except rospy.ROSException:
            raise CallError(f"{self.name}: not available after {timeout:.0f} s") from None

    def _get(self) -> rospy.ServiceProxy:
        with self._lock:
            if self._proxy is None:
                self._proxy = rospy.ServiceProxy(
                    self.name, self.srv_type, persistent=self.persistent
                )
            return self._proxy

    def _drop(self) -> None:
        with self._lock:
            if self._proxy is not None:
                self._proxy.close()
            self._proxy = None

    def __call__(self, *args, **kwargs):
        """Call the service with the request's fields (all of them passed on, so a field named
        ``timeout`` is the request's, not the call's: the wall deadline is ``self.timeout``).

        :raises CallError: on time-out, a dead server or a transport error.
        """
        limit = self.timeout
        for attempt in (0, 1):
            proxy = self._get()
            fut = self._pool.submit(proxy, *args, **kwargs)
            try:
                return fut.result(timeout=limit)
            except FutureTimeout:
                self._drop()
                raise CallError(f"{self.name}: no answer within {limit:.1f} s") from None
            except (rospy.ServiceException, OSError) as e:
                self._drop()  # the server may have restarted: reconnect once
                if attempt == 1 or not self.persistent:
                    raise CallError(f"{self.name}: {e}") from None
        raise CallError(f"{self.name}: unreachable")  # not reached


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
