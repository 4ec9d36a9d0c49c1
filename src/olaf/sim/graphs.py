"""Where the Warp backend's launches run, and their recording as replayable graphs.

The launches run on the simulator's Warp device and, on CUDA, on a torch-created stream shared
with Warp, ordered against the caller's torch stream. A recorded graph (``wp.ScopedCapture``: a
CUDA graph on GPUs, Warp's API capture on the CPU device) replays them without a host
synchronisation; inside a larger capture that the caller began (``external_capture``) the graphs
launch as the plain kernels they hold, which the outer capture records.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Callable

import torch
import warp as wp


class GraphRunner:
    """One simulator's device, stream and recorded graphs (``Simulator.capture_graph`` and
    friends delegate here)."""

    def __init__(self, device, torch_device: torch.device):
        self.device = device
        self.torch_device = torch_device
        self.recording = False  # inside a larger capture (external_capture): launch, no replay
        # CUDA: capture and replay on a torch-created stream shared by warp (capture cannot run on
        # the legacy default stream); scoped() orders it against the caller's stream on the device.
        self.torch_stream = torch.cuda.Stream(torch_device) if device.is_cuda else None
        self.wp_stream = wp.stream_from_torch(self.torch_stream) if device.is_cuda else None
        self._launches: dict[int, Callable[[], None]] = {}  # id(graph) -> its launches
        self.external_graphs: list = []  # Warp's records of external_capture (see there)

    @contextlib.contextmanager
    def scoped(self):
        """Warp device (mjw reads the default device) and, on CUDA, the simulator's stream."""
        with wp.ScopedDevice(self.device):
            if self.recording:  # the capture's stream is ours already (external_capture);
                # no sync on entering: a capturing stream may not wait on an outside event
                with wp.ScopedStream(self.wp_stream, sync_enter=False):
                    yield
            elif self.wp_stream is not None:
                cur = torch.cuda.current_stream(self.torch_device)
                self.torch_stream.wait_stream(cur)  # see the caller's writes
                with wp.ScopedStream(self.wp_stream):
                    yield
                cur.wait_stream(self.torch_stream)  # the caller sees ours
            else:
                yield

    def capture(
        self,
        launches: Callable[[], None],
        save_state: Callable[[], list],
        load_state: Callable[[list], None],
    ) -> wp.Graph:
        """Record ``launches()`` (warp work on the simulator's arrays) as a replayable graph.

        Runs it once first so every module is loaded (capture must not compile), restoring the
        state afterwards (``save_state``/``load_state``). Python's gc is off during capture: a
        collection during capture has corrupted graphs (mjlab, mujoco_warp issues).
        """
        if self.device.is_cuda and not wp.is_mempool_enabled(self.device):
            # mjw.step allocates its solver scratch per call: inside a capture that needs the
            # stream-ordered allocator.
            raise RuntimeError(
                f"CUDA graph capture needs Warp's memory pool on {self.device}: "
                "wp.set_mempool_enabled(device, True), or Simulator(..., use_graph=False)"
            )
        snapshot = save_state()
        with self.scoped():
            launches()
        load_state(snapshot)
        gc_enabled = gc.isenabled()
        gc.disable()
        try:
            with self.scoped():
                with wp.ScopedCapture(device=self.device, stream=self.wp_stream) as capture:
                    launches()
        finally:
            if gc_enabled:
                gc.enable()
        self._launches[id(capture.graph)] = launches
        return capture.graph

    def launch(self, graph: wp.Graph) -> None:
        """Replay a graph from ``capture``, ordered after the caller's torch work.

        Inside ``external_capture`` (a CUDA graph may not be launched into a stream that is
        being captured) its launches run instead, and the outer capture records them."""
        with self.scoped():
            if self.recording:
                self._launches[id(graph)]()
            else:
                wp.capture_launch(graph, stream=self.wp_stream)

    @contextlib.contextmanager
    def external_capture(self, opt, conditional: bool = True):
        """Let a CUDA graph capture that the caller began on this stream record the simulator's
        work too (``opt``: the MuJoCo-Warp model's options; see ``Simulator.external_capture``)."""
        if not self.device.is_cuda:
            raise RuntimeError("external_capture needs a CUDA device")
        was = opt.graph_conditional
        opt.graph_conditional = was and conditional
        wp.capture_begin(stream=self.wp_stream, external=True)
        self.recording = True
        try:
            yield
        finally:
            self.recording = False
            opt.graph_conditional = was
            # the Graph keeps the kernel modules it launched alive: kept with the simulator
            self.external_graphs.append(wp.capture_end(stream=self.wp_stream))
