"""Named presets (``hitl_d:thesis``, ``hitl_hgd:fast`` ...) and policy config files (YAML / JSON).

A config file names a method, optionally the preset it starts from (default ``fast``), and overrides
any field, nested sub-configs included::

    method: hitl_hgd
    preset: fast
    task_objects: [cross, shape_sorter]
    rotation_augmentation_deg: [0, 0, 30]
    training: {steps: 2000, batch_size: 32}
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import yaml

from hitl_study.config import _plain as plain
from hitl_study.config import line_of, read_yaml
from hitl_study.errors import UserInputError
from hitl_study.policy.configuration import (
    CONFIG_CLASSES,
    DEFAULT_PRESET,
    HITL_D,
    HITL_HGD,
    PRESETS,
    WHAT,
    EncoderConfig,
    HitlDConfig,
    HitlHgdConfig,
    PolicyConfig,
    TrainingConfig,
    UNetConfig,
)
from hitl_study.settings import build_settings


def hitl_d_thesis() -> HitlDConfig:
    """HITL-D at the thesis' sizes (docs/policy.md)."""
    return HitlDConfig(
        preset="thesis",
        encoder=EncoderConfig(hidden_dims=(64, 128, 256, 512), out_dim=128, activate_last=False),
        unet=UNetConfig(down_dims=(512, 1024, 2048), blocks_per_level=2),
        training=TrainingConfig(subsample_steps=256),
    )


def hitl_d_fast() -> HitlDConfig:
    """HITL-D sized for a 30 Hz loop on 2 CPU cores (same point count and structure, narrower)."""
    return HitlDConfig(
        preset="fast",
        fps_input_max=8192,
        encoder=EncoderConfig(hidden_dims=(32, 64, 128), out_dim=64, activate_last=False),
        unet=UNetConfig(down_dims=(128, 256), blocks_per_level=1, mid_blocks=1, centre_tap=True),
        training=TrainingConfig(subsample_steps=256, lr=3e-4, warmup_steps=100, batch_size=32),
    )


def hitl_hgd_thesis() -> HitlHgdConfig:
    """HITL-HGD at the thesis' sizes (docs/policy.md)."""
    return HitlHgdConfig(
        preset="thesis",
        encoder=EncoderConfig(hidden_dims=(64, 128, 256), out_dim=64, final_norm=False),
        unet=UNetConfig(down_dims=(512, 1024, 2048), blocks_per_level=2),
        training=TrainingConfig(subsample_steps=1024),
    )


def hitl_hgd_fast() -> HitlHgdConfig:
    """HITL-HGD sized for a 30 Hz loop on 2 CPU cores (same point count and structure, narrower)."""
    return HitlHgdConfig(
        preset="fast",
        fps_input_max=8192,
        encoder=EncoderConfig(hidden_dims=(64, 128, 256), out_dim=64, final_norm=False),
        unet=UNetConfig(down_dims=(128, 256), blocks_per_level=1, mid_blocks=1, centre_tap=True),
        training=TrainingConfig(subsample_steps=1024, lr=3e-4, warmup_steps=100, batch_size=32),
    )


PRESET_FACTORIES: dict[tuple[str, str], Callable[[], PolicyConfig]] = {
    (HITL_D, "thesis"): hitl_d_thesis,
    (HITL_D, "fast"): hitl_d_fast,
    (HITL_HGD, "thesis"): hitl_hgd_thesis,
    (HITL_HGD, "fast"): hitl_hgd_fast,
}


def preset_names() -> list[str]:
    """``method:preset`` names, sorted."""
    return sorted(f"{m}:{p}" for m, p in PRESET_FACTORIES)


def make_config(method: str, preset: str = DEFAULT_PRESET, **overrides) -> PolicyConfig:
    """A preset, with top-level fields replaced (sub-configs as dicts or dataclasses).

    Parameters
    ----------
    method : {"hitl_d", "hitl_hgd"}
    preset : {"thesis", "fast"}
    **overrides
        Field values; a dict for a sub-config overrides only the keys it names.

    Returns
    -------
    HitlDConfig or HitlHgdConfig
    """
    if method not in CONFIG_CLASSES:
        raise UserInputError(f"unknown policy method {method!r} (known: {', '.join(CONFIG_CLASSES)})",
                             key="method")
    if (method, preset) not in PRESET_FACTORIES:
        raise UserInputError(f"unknown preset {preset!r} (known: {', '.join(PRESETS)})", key="preset")
    base = PRESET_FACTORIES[(method, preset)]().to_dict()
    return config_from_dict(_merge(base, overrides))


def _merge(base: dict, extra: dict) -> dict:
    """``base`` with ``extra`` on top; a mapping onto a mapping (a sub-config) merges key by key."""
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def config_from_dict(data: dict) -> PolicyConfig:
    """Build and validate a config from a plain dict holding ``method`` (as :meth:`to_dict` writes).

    Raises
    ------
    UserInputError
        Unknown method or key, wrong type, or an invalid value, naming the dotted key.
    """
    data = dict(data)
    method = data.pop("method", None)
    if method not in CONFIG_CLASSES:
        raise UserInputError(f"must be one of {', '.join(CONFIG_CLASSES)} (got {method!r})", key="method")
    return build_settings(CONFIG_CLASSES[method], data, WHAT)


def load_config_file(path: str | Path) -> PolicyConfig:
    """Read a policy config file (``.yaml``/``.yml``/``.json``), merged onto its preset.

    Errors name the file, the line (YAML) and the key.
    """
    path = Path(path)
    if path.suffix == ".json":
        if not path.is_file():
            raise UserInputError("no such file", path=path)
        try:
            document = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise UserInputError(f"not valid JSON: {exc.msg}", path=path, line=exc.lineno) from None
    else:
        document = read_yaml(path)
    if not isinstance(document, dict):
        raise UserInputError("expected a mapping with a 'method' key", path=path)
    data = plain(document)
    method = data.get("method")
    preset = data.setdefault("preset", DEFAULT_PRESET)
    try:
        if method not in CONFIG_CLASSES:
            raise UserInputError(f"must be one of {', '.join(CONFIG_CLASSES)} (got {method!r})", key="method")
        if (method, preset) not in PRESET_FACTORIES:
            raise UserInputError(f"unknown preset {preset!r} (known: {', '.join(PRESETS)})", key="preset")
        base = PRESET_FACTORIES[(method, preset)]().to_dict()
        return config_from_dict(_merge(base, data))
    except UserInputError as exc:
        raise UserInputError(exc.message, path=path, line=line_of(document, exc.key), key=exc.key) from None


def resolve_config(spec: str | Path) -> PolicyConfig:
    """A preset name (``hitl_d``, ``hitl_d:thesis``) or a config file path.

    Returns
    -------
    HitlDConfig or HitlHgdConfig

    Raises
    ------
    UserInputError
        Neither a known preset nor an existing file.
    """
    text = str(spec)
    method, _, preset = text.partition(":")
    if method in CONFIG_CLASSES and not Path(text).exists():
        return make_config(method, preset or DEFAULT_PRESET)
    path = Path(text)
    if not path.exists():
        raise UserInputError(
            f"{text!r} is neither a preset ({', '.join(preset_names())}) nor an existing config file"
        )
    return load_config_file(path)


def save_config_file(config: PolicyConfig, path: str | Path) -> Path:
    """Write ``config`` as YAML (or JSON for a ``.json`` path) that :func:`load_config_file` reads back."""
    path = Path(path)
    data = config.to_dict()
    data = {"method": data.pop("method"), "preset": config.preset, **{k: v for k, v in data.items() if k != "preset"}}
    data = json.loads(json.dumps(data))  # tuples -> lists
    if path.suffix == ".json":
        path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    else:
        path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path
