"""Registers BHAReach-v0 when gymnasium is imported, so ``gymnasium.make("BHAReach-v0")`` needs no
``import bha_gym`` first.

Gymnasium >= 1.0 no longer loads the ``gymnasium.envs`` entry points (its plugin loader was removed
in 1.0), so the wheel ships ``bha_gym.pth``, which Python's ``site`` runs at start-up: it calls
:func:`install`, which costs nothing until gymnasium is imported (this module imports neither
gymnasium nor the project). After gymnasium's own import has finished it runs
``bha_gym.registration.register_envs``, the function this distribution's ``gymnasium.envs`` entry
point names. A failure there is a warning, never a failed ``import gymnasium``.
"""

import sys
import warnings

_TARGET = "gymnasium"


def _register() -> None:
    try:
        from bha_gym.registration import register_envs

        register_envs()
    except Exception as exc:  # noqa: BLE001 - never break `import gymnasium` for everyone in this environment
        warnings.warn(f"bha-twin: BHAReach-v0 not registered ({type(exc).__name__}: {exc}); use gymnasium.make('bha_gym:BHAReach-v0')", stacklevel=2)


class _AfterImport:
    """One-shot finder: finds gymnasium through the other finders and runs :func:`_register` after its module has executed."""

    def find_spec(self, name, path, target=None):  # noqa: ANN001, ANN201 - the importlib protocol
        if name != _TARGET:
            return None
        import importlib.util  # here, not at start-up

        sys.meta_path.remove(self)  # one shot, and no recursion into ourselves
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        run = spec.loader.exec_module

        def exec_module(module):  # noqa: ANN001, ANN202
            run(module)
            _register()

        spec.loader.exec_module = exec_module  # type: ignore[method-assign]  # this spec's own loader instance
        return spec


def install() -> None:
    """Register now if gymnasium is already imported, else as soon as it is."""
    if _TARGET in sys.modules:
        _register()
    elif not any(isinstance(f, _AfterImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterImport())
