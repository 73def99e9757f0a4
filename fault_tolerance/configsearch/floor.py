"""The dexterity floor of a search: :mod:`fault_tolerance.core.floor` (kept importable here)."""

from fault_tolerance.core.floor import DEFAULT_FLOOR_FRACTION, DexterityFloor, default_floor

__all__ = ["DEFAULT_FLOOR_FRACTION", "DexterityFloor", "default_floor"]
