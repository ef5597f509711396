"""A library built in a background thread while the caller goes on (in CasADi's VM).

A first run on a large model waits seconds for gcc, while CasADi's VM gives
the same numbers at once, only slower.  :class:`BackgroundLibrary` starts the
build in a thread (only files and the compiler's processes there, no CasADi)
and :meth:`~BackgroundLibrary.get` loads the library in the caller's thread
once it is built, through :func:`equipoise.codegen.cache.load_library`: the
verified file, never a half-written one (the cache renames a finished build
into place).  The thread is not a daemon: a process that ends during a build
waits for it, so that the next one finds the library in the cache.
"""

from __future__ import annotations

import logging
import threading

from equipoise.codegen.cache import build_library, load_library, log_fallback
from equipoise.errors import CacheSecurityError

log = logging.getLogger("equipoise.codegen.cache")


class BackgroundLibrary:
    """``source`` being compiled in a thread; :meth:`get` is the loaded library once it is there."""

    def __init__(self, source, *, label: str, flags, compiler, loader):
        self._source, self._label, self._flags, self._compiler = source, label, flags, compiler
        self._loader = loader
        self._lib = None
        self._vm_only = False
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._build, name=f"equipoise build {label}")
        self._thread.start()

    def _build(self) -> None:
        try:
            build_library(self._source, label=self._label, flags=self._flags, compiler=self._compiler)
        except BaseException as exc:  # handed to the caller's thread by get(); said at once in case no call comes
            self._error = exc
            log.error("equipoise: building kernel %s failed: %s", self._label, str(exc).splitlines()[0])

    @property
    def building(self) -> bool:
        return self._thread.is_alive()

    def get(self):
        """The loaded library; ``None`` while it is being built, or for good when the cache cannot be written
        (one warning: the runs stay in the VM).  A failed compilation or an unsafe cache raises here."""
        if self._lib is not None or self._vm_only or self._thread.is_alive():
            return self._lib
        self._thread.join()
        if isinstance(self._error, OSError) and not isinstance(self._error, CacheSecurityError):
            log_fallback(f"the kernel cache cannot be written ({self._error.strerror or self._error})")
            self._vm_only = True
            return None
        if self._error is not None:
            raise self._error
        self._lib = load_library(self._source, self._loader, label=self._label, flags=self._flags,
                                 compiler=self._compiler)
        return self._lib

    def wait(self):
        """:meth:`get` after the build has finished."""
        self._thread.join()
        return self.get()
