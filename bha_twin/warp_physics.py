"""The physics of TwinBatch(backend="warp"): N twins' ``mj_step`` calls on MuJoCo Warp (optional extra).

Only the physics moves to the Warp device; the tick code (bha.twin.twin._Ticks: potentiometers, length
controller, chambers) stays in numpy on the host, so every tick copies the (N, nu) controls to the
device and the (N, nsensordata) sensors back. Between calls of the batch the device holds the state;
after each call it is copied into the host ``mujoco.batch.Batch`` (qpos, qvel, act, warm start), which
then serves reset, ``qpos``, ``get_data`` and the instability check as with the default backend.
Resets run on the host Batch (keyframe + mj_forward in float64) and are uploaded.

Warp computes in float32: the twins track the CPU backend within a tolerance, not to the bit
(tests/test_warp.py). Time is kept in float64 on the host, substep by substep as mj_step adds it, so the
observations' times equal the default backend's exactly.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from mujoco import batch as mj_batch
from numpy.typing import NDArray

INSTALL = "pip install 'bha-twin[warp]'"
# The state a step reads besides ctrl (uploaded each tick); mjSTATE_INTEGRATION's other parts (applied
# forces, mocap, userdata, plasticity) are unused by the twin's model and stay at their defaults.
_STATE = ("qpos", "qvel", "act", "qacc_warmstart")


def import_warp() -> tuple[Any, Any]:
    """(mujoco_warp, warp), imported only when the warp backend is asked for: the extra is optional."""
    try:
        import mujoco_warp
        import warp
    except ImportError as e:
        raise ImportError(f"backend='warp' needs mujoco_warp, the warp extra: {INSTALL} ({e})") from None
    return mujoco_warp, warp


class WarpPhysics:
    """N worlds of ``model`` on a Warp device, mirroring the host Batch ``batch``.

    Args:
        batch: the host batch (nsim worlds) whose ctrl the tick code writes and whose state this mirrors.
        model: the batch's MjModel (one for all worlds).
        nstep: physics steps per controller tick.
        device: a Warp device name ("cpu", "cuda:0"); default CUDA if Warp sees a GPU, else CPU.
    """

    def __init__(self, batch: mj_batch.Batch, model: mujoco.MjModel, nstep: int, device: str | None = None) -> None:
        self._mjw, self._wp = mjw, wp = import_warp()
        self.device = wp.get_device(device if device else "cuda" if wp.get_cuda_device_count() else "cpu")
        self._batch, self._nstep, self._dt = batch, int(nstep), model.opt.timestep
        n = batch.nsim
        pinned = self.device.is_cuda  # page-locked host buffers: the per-tick copies go by DMA
        with wp.ScopedDevice(self.device):
            try:
                self._m = mjw.put_model(model)
            except NotImplementedError as e:  # a feature mujoco_warp lacks: say so rather than run without it
                raise ValueError(f"backend='warp': mujoco_warp {mjw.__version__} cannot run this model: {e}") from e
            self._d = mjw.put_data(model, mujoco.MjData(model), nworld=n)
        self._ctrl_in = wp.zeros((n, model.nu), dtype=wp.float32, device="cpu", pinned=pinned)
        self._sd_out = wp.zeros((n, model.nsensordata), dtype=wp.float32, device="cpu", pinned=pinned)
        self._ctrl, self._time = batch.bind("ctrl"), batch.bind("time")
        self.sensordata = np.zeros((n, model.nsensordata))  # what the tick code reads, float64 as MuJoCo's

    def load(self, ids: NDArray[np.intp]) -> None:
        """After a host reset of worlds ``ids``: upload the host state (all worlds: the others' host rows
        are their device state, float32 -> float64 -> float32 exactly) and take the reset rows' sensors."""
        wp, b = self._wp, self._batch
        for name in (*_STATE, "ctrl", "time"):
            host = b.bind(name)
            if host.size:
                wp.copy(getattr(self._d, name), wp.array(host.astype(np.float32), device="cpu"))
        self.sensordata[ids] = b.bind("sensordata")[ids]

    def step(self) -> None:
        """One controller tick of all N worlds: controls in, nstep Warp steps, sensors out."""
        self.upload()
        self.physics()
        self.download()
        for _ in range(self._nstep):  # as mj_step: time += timestep once per substep, in float64
            self._time += self._dt

    # the three parts of a tick, apart so that benchmarks/warp.py can time the copies and the physics
    def upload(self) -> None:
        """The host batch's (N, nu) controls to the device."""
        self._ctrl_in.numpy()[...] = self._ctrl  # host view of the staging buffer: float64 -> float32
        self._wp.copy(self._d.ctrl, self._ctrl_in)

    def physics(self) -> None:
        """nstep mujoco_warp steps of all N worlds, finished before returning."""
        wp = self._wp
        with wp.ScopedDevice(self.device):  # mujoco_warp launches on the current device
            for _ in range(self._nstep):
                self._mjw.step(self._m, self._d)
        wp.synchronize_device(self.device)

    def download(self) -> None:
        """The device's (N, nsensordata) sensors into :attr:`sensordata`."""
        self._wp.copy(self._sd_out, self._d.sensordata)
        self._wp.synchronize_device(self.device)
        self.sensordata[...] = self._sd_out.numpy()

    def store(self) -> NDArray[np.bool_]:
        """Copy the device state into the host batch; return the (N,) worlds whose buffers overflowed."""
        b = self._batch
        for name in _STATE:
            host = b.bind(name)
            if host.size:
                host[...] = getattr(self._d, name).numpy()
        return self._d.overflow.numpy() != 0
