"""One thread at a time: the guard of every object that owns C state (a Plant's MjData and plugin
memory, a BatchEnv's copies, a compiled loop's record, a compiled controller).

Such an object is not shareable between threads *at the same time*: two threads inside MuJoCo or
the compiled loop on one MjData corrupt it (and can kill the process). The policy is to refuse, not
to serialise: a call made while another thread is inside a call on the same object raises
``ConcurrentUse`` naming the object, before anything is touched; the first call goes on undisturbed.
Handing an object from one thread to another between calls is fine. A refusal, rather than a lock,
because two threads stepping one simulation interleave their steps in an order that changes from
run to run: a lock would turn a crash into silently irreproducible results.

Nesting in one thread is allowed (a BatchEnv step entering its copies' Plants, a Plant method
calling another). The guard holds a ``threading.Lock``, so it cannot be pickled itself: a copy or an
unpickled object gets a fresh, free guard (``__reduce__``). Tests: tests/plant/test_threads.py,
tests/env/test_batch_env.py, tests/loop/test_compiled_loop.py.
"""
import contextlib
import functools
import threading

_ident = threading.get_ident


class ConcurrentUse(RuntimeError):
    """A second thread called an object another thread is using (see the module docstring)."""


def _thread_name(ident):
    for t in threading.enumerate():
        if t.ident == ident:
            return repr(t.name)
    return f"id {ident}"


class OneThread:
    """``with guard:`` around every call that touches the owner's C state. ``what`` names the
    owner in the error (e.g. "Plant", "BatchEnv")."""

    __slots__ = ("what", "_lock", "_owner", "_depth")

    def __init__(self, what):
        self.what = what
        self._lock = threading.Lock()
        self._owner = None
        self._depth = 0

    def __enter__(self):
        me = _ident()
        # only this thread ever writes its own id here, so the test needs no lock
        if self._owner != me:
            if not self._lock.acquire(blocking=False):
                self.refuse(me)
            self._owner = me
        self._depth += 1
        return self

    def __exit__(self, *exc):
        self._depth -= 1
        if not self._depth:
            self._owner = None
            self._lock.release()

    def refuse(self, me=None):
        owner = self._owner
        raise ConcurrentUse(
            f"{self.what}: called from thread {_thread_name(me or _ident())} while thread "
            f"{_thread_name(owner)} is inside a call on the same {self.what}. A {self.what} belongs to "
            f"one thread at a time (it owns C state that two threads would corrupt): give each thread "
            f"its own (copy.deepcopy), or let one thread finish before the other starts")

    def __reduce__(self):
        return (type(self), (self.what,))


def exclusive(method):
    """Decorator: ``method`` runs inside ``self._guard`` (a ``OneThread``)."""
    @functools.wraps(method)
    def guarded(self, *args, **kwargs):
        with self._guard:
            return method(self, *args, **kwargs)
    return guarded


_claims_lock = threading.Lock()
_claims = {}        # address -> [thread ident, depth] of the C blocks claimed right now


class Claim:
    """``with Claim(address, what):`` the guard of a C block known by its address only (a compiled
    controller a loop drives with, whose Python owner the loop does not hold): the same policy as
    ``OneThread``, through a process-wide table that keeps only the blocks in use."""

    __slots__ = ("address", "what")

    def __init__(self, address, what):
        self.address, self.what = address, what

    def __enter__(self):
        if not self.address:
            return self
        me = _ident()
        with _claims_lock:
            held = _claims.get(self.address)
            if held is None:
                _claims[self.address] = [me, 1]
                return self
            if held[0] == me:
                held[1] += 1
                return self
            owner = held[0]
        guard = OneThread(self.what)
        guard._owner = owner
        guard.refuse(me)

    def __exit__(self, *exc):
        if not self.address:
            return
        with _claims_lock:
            held = _claims[self.address]
            held[1] -= 1
            if not held[1]:
                del _claims[self.address]


class AllOf:
    """``with AllOf(guards):`` every guard held for the block (those entered are released if one
    refuses). Claims of no address are left out at construction (they guard nothing)."""

    __slots__ = ("guards",)

    def __init__(self, guards):
        self.guards = tuple(g for g in guards if not isinstance(g, Claim) or g.address)

    def __enter__(self):
        entered = 0
        try:
            for g in self.guards:
                g.__enter__()
                entered += 1
        except BaseException:
            for g in reversed(self.guards[:entered]):
                g.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc):
        for g in reversed(self.guards):
            g.__exit__(None, None, None)


@contextlib.contextmanager
def held_by_another_thread(guard):
    """The block runs while a helper thread is inside ``guard`` (a ``OneThread`` or ``Claim``): what
    a second thread meets, deterministically (the tests of every guarded object use it)."""
    entered, leave = threading.Event(), threading.Event()
    errors = []

    def hold():
        try:
            with guard:
                entered.set()
                leave.wait()
        except BaseException as e:   # noqa: BLE001 - handed to the caller below
            errors.append(e)
            entered.set()

    t = threading.Thread(target=hold, name="holder")
    t.start()
    entered.wait()
    try:
        if errors:
            raise errors[0]
        yield
    finally:
        leave.set()
        t.join()
