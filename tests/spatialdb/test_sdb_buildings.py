"""The shipped buildings, the summary, the persons table and place resolution."""

from __future__ import annotations

import pytest

from executive.errors import ConfigErrors, PlanningError, UserError
from executive.spatialdb import (
    Building,
    PersonsTable,
    PlaceError,
    building_summary,
    load_building,
    validate_building,
)
from tests.spatialdb.conftest import ROBOBENCH, TINY


def test_robobench_summary_counts(robobench: Building) -> None:
    s = building_summary(robobench)
    assert s["name"] == "robobench"
    assert s["levels"] == 3
    assert s["corridors"] == 15
    assert s["elevators"] == 2
    assert s["offices"] == 84
    assert s["automatic_doors"] == 17
    assert s["chargers"] == 1
    assert s["persons"] >= 84
    assert 1550 <= s["area_m2"] <= 1650
    assert [lv["corridors"] for lv in s["per_level"]] == [5, 5, 5]
    assert sum(lv["offices"] for lv in s["per_level"]) == 84
    for key in ("levels", "corridors", "offices", "rooms", "doors", "automatic_doors",
                "elevators", "persons", "wall_elements", "door_signs", "chargers"):
        assert isinstance(s[key], int), key


def test_robobench_details(robobench: Building) -> None:
    usages = [o.usage for c in robobench.corridors for o in c.offices]
    assert usages.count("post") == 1 and usages.count("kitchen") == 1
    for number in (30, 31):
        assert robobench.stop_levels(number) == (0, 1, 2)
    elevator_doors = [e for c in robobench.corridors for _, e in c.doors() if e.type == 14]
    fire_doors = [e for c in robobench.corridors for _, e in c.doors() if e.type == 13]
    assert (len(elevator_doors), len(fire_doors)) == (6, 11)
    types = {e.type for c in robobench.corridors for _, e in c.elements()}
    assert {11, 13, 14, 16, 21, 31, 36, 41, 46} <= types
    first = robobench.corridor(0)
    assert first.name == "T0-Roboter" and first.right_wall.elements[5].phone_ref == "C2-T11"
    assert validate_building(robobench) == []


def test_tiny_is_valid(tiny: Building) -> None:
    s = building_summary(tiny)
    assert (s["levels"], s["corridors"], s["elevators"]) == (2, 3, 1)
    assert s["chargers"] == 1 and s["automatic_doors"] == 3
    assert validate_building(tiny) == []


def test_persons_lookups_with_umlauts_and_ambiguity(robobench: Building) -> None:
    persons = robobench.persons
    assert persons is not None
    assert [p.door for p in persons.by_name("Müller, Anna")] == ["C2-T11"]
    assert [p.door for p in persons.by_name("Anna Müller")] == ["C2-T11"]
    assert [p.door for p in persons.by_name("müller, ANNA")] == ["C2-T11"]
    assert len(persons.by_name("Müller")) == 2
    assert persons.by_name("Mueller") == []
    (anna,) = persons.by_door("C2-T11")
    assert persons.by_telephone(anna.telephone) == [anna]
    assert len(list(persons)) == len(persons)


def test_persons_csv_errors_name_file_and_line(tmp_path) -> None:
    path = tmp_path / "p.csv"
    path.write_text("surname,first_name,email,telephone,door\nA,b,a@b.example,1,X\n,c,,2,Y\n"
                    "D,e,broken,3,Z\n", encoding="utf-8")
    with pytest.raises(ConfigErrors) as info:
        PersonsTable.from_csv(path)
    assert [str(e) for e in info.value.errors] == [
        f"{path}:3: empty surname", f"{path}:4: bad email 'broken'"]


def test_find_place(robobench: Building) -> None:
    place = robobench.find_place("Müller, Anna")
    assert (place.office, place.corridor, place.floor, place.side) == ("C2-T11", 0, 0, "R")
    assert place.along_m == pytest.approx(4.84)  # the middle of the door at 434..534 cm
    assert place.person == "Müller, Anna"
    assert robobench.find_place("C2-T11").office == "C2-T11"
    assert robobench.find_place("post").usage == "post"
    assert robobench.find_place("kitchen").floor == 0
    with pytest.raises(PlaceError) as info:
        robobench.find_place("Müller")
    assert "ambiguous" in str(info.value) and len(info.value.candidates) == 2
    assert isinstance(info.value, PlanningError) and isinstance(info.value, UserError)
    with pytest.raises(PlaceError, match="unknown place 'C2-T99'"):
        robobench.find_place("C2-T99")


def test_load_building_accepts_the_file_and_the_folder() -> None:
    assert load_building(TINY / "tiny.sdb") == load_building(TINY)
    assert load_building(ROBOBENCH, check=False).persons is not None


def test_load_building_reports_missing_folder(tmp_path) -> None:
    with pytest.raises(ConfigErrors, match="holds no .sdb file"):
        load_building(tmp_path)
