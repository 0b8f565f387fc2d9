"""The effect registry: every effect that names others (requires, excludes) names registered ones.

A misspelt name in ``excludes`` is silently never true (projection once excluded a
"consistent_pressure" that does not exist, so a case could run both pressure forces)."""
from scene.effects import EFFECTS, _load_catalogues


def test_requires_and_excludes_name_registered_effects():
    _load_catalogues()
    unknown = [(name, other) for name, cls in EFFECTS.items() for other in cls.requires + cls.excludes
               if other not in EFFECTS]
    assert unknown == []
