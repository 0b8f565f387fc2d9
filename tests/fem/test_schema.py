"""Bad [structure] input is refused with a CaseError that names the key."""
import pytest

from tests.fem.conftest import STEEL, cantilever_case, make_case
from scene.schema import CaseError


def tank(**geometry):
    g = {"kind": "cylindrical_tank", "radius": 1.0, "height": 1.0, "wall_thickness": 0.02}
    g.update(geometry)
    return {"geometry": g, "material": dict(STEEL)}


@pytest.mark.parametrize("structure, key", [
    (tank(radius=None), "structure.geometry.radius"),
    (tank(radius=-1.0), "structure.geometry.radius"),
    (tank(kind="sphere"), "structure.geometry.kind"),
    (tank(roof="fixed"), "structure.geometry.roof_thickness"),
    (tank(length=2.0), "structure.geometry.length"),
    (dict(tank(), supports=[{"region": "bottom"}]), "structure.supports[0].region"),
    (dict(tank(), loads=[{"kind": "hydrostatic", "region": "wetted"}]), "structure.loads[0].surface_level"),
    (dict(tank(), loads=[{"kind": "wind", "region": "wetted"}]), "structure.loads[0].kind"),
    (dict(tank(), interface={"region": "inside"}), "structure.interface.region"),
    (dict(tank(), damping={"ratios": [0.02, 0.02]}), "structure.damping.ratios"),
    (dict(tank(), mesh={"circumferential": 7}), "structure.mesh.circumferential"),
    (dict(tank(), materail={}), "structure.materail"),
    ({"geometry": tank()["geometry"], "material": {"E": 1e9, "nu": 0.6, "density": 1.0}}, "structure.material.nu"),
    (cantilever_case(div=(4, 1, 1)) | {"mesh": {}}, "structure.mesh.divisions"),
])
def test_bad_input_names_the_key(structure, key):
    with pytest.raises(CaseError) as err:
        make_case(structure)
    assert err.value.key == key, str(err.value)


def test_structure_needs_three_dimensions():
    with pytest.raises(CaseError) as err:
        make_case(tank(), dimension=2)
    assert err.value.key == "case.dimension"
