"""The client of hdcad's build service: one process of hdcad's environment per FreeCAD session.

It runs ``python -m hdcad.freecad.service`` with the interpreter the Mod folder
names, sends one JSON request per line and reads one reply per line. The
process imports hdcad once and keeps the last built parts, so only the first
request pays for the imports. A process that has ended is started again on the
next request.
"""

import json
import subprocess
import threading


class ServiceError(Exception):
    """A request hdcad refused or could not do: the one-line message, and its kind.

    kind: "design" for a value hdcad cannot use (the message names the key and the
    value), "failure" for a failure of the kernel or of the service itself.
    """

    def __init__(self, message, kind="failure"):
        super().__init__(message)
        self.kind = kind


class _Ended(ServiceError):
    """The service's process ended during a request."""


class Service:
    def __init__(self, python):
        self.python = python
        self._process = None
        self._lock = threading.Lock()

    def start(self):
        """Start the process if it is not running; returns at once (the imports go on in the process)."""
        if self._process is not None and self._process.poll() is None:
            return
        try:
            self._process = subprocess.Popen(
                [self.python, "-m", "hdcad.freecad.service"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                text=True, bufsize=1)
        except OSError as err:
            self._process = None
            raise ServiceError(f"hdcad's interpreter {self.python}: cannot start ({err.strerror})") from None
        self._ready = False

    def _reply(self):
        line = self._process.stdout.readline()
        if not line:
            code = self._process.wait()
            self._process = None
            raise _Ended(f"hdcad's service ended (exit status {code}); see FreeCAD's console")
        return json.loads(line)

    def request(self, op, progress=None, **arguments):
        """One request; returns the reply's fields. progress(generation, total) is called as they arrive.

        A service that has ended (killed, or out of memory) is started again and asked once more:
        every request can be repeated.
        """
        if not self._lock.acquire(blocking=False):
            raise ServiceError("hdcad is busy with another request")
        try:
            try:
                return self._exchange(op, progress, arguments)
            except _Ended:
                return self._exchange(op, progress, arguments)
        finally:
            self._lock.release()

    def _exchange(self, op, progress, arguments):
        try:
            self.start()
            if not self._ready:
                hello = self._reply()
                if not hello.get("ready"):
                    raise ServiceError(f"hdcad's service did not start: {hello.get('error', hello)}")
                self._ready = True
            self._process.stdin.write(json.dumps({"op": op, **arguments}) + "\n")
            self._process.stdin.flush()
            while True:
                reply = self._reply()
                if "progress" in reply:
                    if progress is not None:
                        progress(*reply["progress"])
                    continue
                if not reply.get("ok"):
                    raise ServiceError(reply.get("error", "no message"), reply.get("kind", "failure"))
                return reply
        except BrokenPipeError:
            code = self._process.wait()
            self._process = None
            raise _Ended(f"hdcad's service ended (exit status {code})") from None
        except ValueError as err:  # not JSON: something other than the service wrote to its stdout
            self.stop()
            raise ServiceError(f"hdcad's service failed: {err}") from None

    def stop(self):
        process, self._process = self._process, None
        if process is not None and process.poll() is None:
            process.stdin.close()
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
