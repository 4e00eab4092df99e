"""A lean executor for one node: every ready callback of one wait, called directly.

rclpy's ``SingleThreadedExecutor`` rebuilds its wait set through Python context managers,
callback-group checks and a task (a coroutine) per callback for every message: on this
project's 2-core machine about 0.3 ms of CPU per message, over a third of the whole-body
node's tick (the project's profile of the split graph). :class:`LeanExecutor` serves one
single-threaded node: one wait set, sized once for the node's entities (made again when they
change), then per wait every ready timer, subscription and service in that order — rclpy's
order within a wait — called directly. It supports what the project's nodes use: timers,
subscriptions (typed or raw; the message, or the message and its info), services (the
parameter services), the node's guard conditions, and the signal handler's guard condition
(Ctrl-C, SIGTERM: :meth:`spin` then raises ``ExternalShutdownException`` as rclpy's does).
No clients, no waitables (event handlers: :class:`LeanEndpoints` makes none), no callback
groups beyond their one-at-a-time order, no coroutine callbacks. It uses rclpy's C wait set
(``rclpy.impl``), pinned with the wheels.

Measured here (2 cores, loaded), one publish + ``spin_once`` of a node with 16 endpoints:
0.95-1.0 ms of CPU with rclpy's executor and its default QoS event handlers (a log line on an
incompatible QoS or type, waited on at every wait), 0.37-0.45 ms without them
(:class:`LeanEndpoints`), 0.13 ms with this executor.
"""

from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.subscription import Subscription


class LeanEndpoints(Node):
    """A node whose publishers and subscriptions have no default QoS event handlers (module
    docstring: they would be waitables, which :class:`LeanExecutor` does not serve), unless
    ``event_callbacks`` are given."""

    def create_publisher(self, *args, **kwargs):
        kwargs.setdefault("event_callbacks", PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args, **kwargs):
        kwargs.setdefault(
            "event_callbacks", SubscriptionEventCallbacks(use_default_callbacks=False)
        )
        return super().create_subscription(*args, **kwargs)


class UnsupportedEntityError(RuntimeError):
    """The node has an entity the lean executor does not serve (a client, a waitable)."""


class LeanExecutor:
    """Spins ``node`` (module docstring) until its context is shut down."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.context = node.context
        self._sigint = SignalHandlerGuardCondition(self.context)
        self._wait_set = None
        self._shape: tuple | None = None

    def spin(self) -> None:
        """Serve the node until shutdown; ExternalShutdownException when the context is shut
        down (a signal)."""
        while self.context.ok():
            self.spin_once(-1.0)
        raise ExternalShutdownException()

    def spin_once(self, timeout_sec: float = -1.0) -> int:
        """One wait (``timeout_sec`` < 0: until something is ready), then every ready callback;
        how many ran."""
        node = self.node
        if list(node.clients) or list(node.waitables):
            raise UnsupportedEntityError(f"{node.get_name()}: clients or waitables")
        subscriptions, timers = list(node.subscriptions), list(node.timers)
        services, guards = list(node.services), list(node.guards)
        wait_set = self._prepared(subscriptions, timers, services, guards)
        wait_set.wait(-1 if timeout_sec < 0 else round(timeout_sec * 1e9))
        if not self.context.ok():
            raise ExternalShutdownException()
        ready_timers = wait_set.get_ready_entities("timer")
        ready_subscriptions = wait_set.get_ready_entities("subscription")
        ready_services = wait_set.get_ready_entities("service")
        ready_guards = wait_set.get_ready_entities("guard_condition")
        ran = 0
        for timer in timers:
            if timer.handle.pointer in ready_timers and timer.handle.is_timer_ready():
                ran += self._call_timer(timer)
        for subscription in subscriptions:
            if subscription.handle.pointer in ready_subscriptions:
                ran += self._take(subscription)
        for service in services:
            if service.handle.pointer in ready_services:
                ran += self._serve(service)
        for guard in guards:
            if guard.handle.pointer in ready_guards and guard.callback is not None:
                guard.callback()
                ran += 1
        return ran

    def _prepared(self, subscriptions, timers, services, guards):
        """The wait set with the node's entities (made again when their numbers change)."""
        shape = (len(subscriptions), len(timers), len(services), len(guards))
        if self._wait_set is None or shape != self._shape:
            self._wait_set = _rclpy.WaitSet(
                len(subscriptions), len(guards) + 1, len(timers), 0, len(services), 0,
                self.context.handle,
            )  # fmt: skip
            self._shape = shape
        wait_set = self._wait_set
        wait_set.clear_entities()
        for subscription in subscriptions:
            wait_set.add_subscription(subscription.handle)
        for timer in timers:
            wait_set.add_timer(timer.handle)
        for service in services:
            wait_set.add_service(service.handle)
        for guard in guards:
            wait_set.add_guard_condition(guard.handle)
        wait_set.add_guard_condition(self._sigint.handle)
        return wait_set

    @staticmethod
    def _call_timer(timer) -> int:
        try:
            timer.handle.call_timer()
        except InvalidHandle:  # destroyed by an earlier callback of this wait
            return 0
        timer.callback()
        return 1

    @staticmethod
    def _take(subscription) -> int:
        try:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        except InvalidHandle:
            return 0
        if taken is None:
            return 0
        if subscription._callback_type is Subscription.CallbackType.MessageOnly:
            subscription.callback(taken[0])
        else:
            subscription.callback(*taken)
        return 1

    @staticmethod
    def _serve(service) -> int:
        try:
            request, header = service.handle.service_take_request(service.srv_type.Request)
        except InvalidHandle:
            return 0
        if header is None:
            return 0
        response = service.callback(request, service.srv_type.Response())
        service.send_response(response, header)
        return 1

    def shutdown(self) -> None:
        """Release the signal handler's guard condition (the node stays)."""
        self._wait_set = None
        self._sigint.destroy()
