"""Memory map and linker: the 'C32 map is whole and disjoint, placement fits or refuses."""

import pytest

from firmware_model.memmap import (
    C32_MAP,
    DEVICE_ADDRESSES,
    PERIPHERAL_REGISTERS,
    ArraySpec,
    LinkError,
    Region,
    UnmappedAddress,
    c32_map,
    check_map,
    link,
    region_of,
)


def test_c32_map_regions_are_disjoint_and_cover_24_bits():
    check_map(C32_MAP)
    spans = sorted((r.start, r.end) for r in C32_MAP)
    assert all(a[1] < b[0] for a, b in zip(spans, spans[1:]))


def test_overlapping_map_is_rejected():
    bad = C32_MAP + (Region("extra", 0x87FE80, 0x87FE8F, 32, 0, "ram"),)
    with pytest.raises(ValueError, match="overlaps"):
        check_map(bad)


def test_on_chip_blocks_are_256_words_at_the_ti_addresses():
    ram0, ram1 = region_of(0x87FE00), region_of(0x87FFFF)
    assert (ram0.name, ram0.start, ram0.words) == ("RAM0", 0x87FE00, 256)
    assert (ram1.name, ram1.start, ram1.words) == ("RAM1", 0x87FF00, 256)


@pytest.mark.parametrize("address", [0x800000, 0x809800, 0x87FDFF, 0x1000000, -1])
def test_unmapped_access_raises(address):
    with pytest.raises(UnmappedAddress):
        region_of(address)


def test_registers_and_devices_sit_in_their_regions():
    assert {region_of(a).name for a in PERIPHERAL_REGISTERS.values()} == {"peripherals"}
    assert {region_of(a).name for a in DEVICE_ADDRESSES.values()} == {"IOSTRB"}


def test_wait_states_and_width_configure_the_strobes():
    m = {r.name: r for r in c32_map(strb0_wait=3, iostrb_wait=2, strb0_width=16)}
    assert (m["STRB0"].wait_states, m["STRB0"].transfers()) == (3, 2)
    assert m["IOSTRB"].wait_states == 2 and m["RAM0"].wait_states == 0
    with pytest.raises(ValueError, match="WTCNT"):
        c32_map(strb0_wait=8)


def test_onchip_policy_fills_ram0_then_ram1_then_sram():
    image = link([ArraySpec("a", 200), ArraySpec("b", 100), ArraySpec("c", 300)])
    assert [(p.region, p.start) for p in image.placements] == [
        ("RAM0", 0x87FE00), ("RAM1", 0x87FF00), ("STRB0", 0)]
    assert image.words_used() == {"RAM0": 200, "RAM1": 100, "STRB0": 300}


def test_hot_policy_places_per_sample_arrays_first_largest_first():
    arrays = [ArraySpec("tables", 250, 1 / 128), ArraySpec("small", 10, 1.0),
              ArraySpec("big", 200, 1.0)]
    regions = {p.name: p.region for p in link(arrays, policy="hot").placements}
    assert regions == {"big": "RAM0", "small": "RAM0", "tables": "RAM1"}
    regions = {p.name: p.region for p in link(arrays, policy="onchip").placements}
    assert regions["tables"] == "RAM0" and regions["big"] == "RAM1"


def test_pin_and_external_policy():
    arrays = [ArraySpec("a", 10), ArraySpec("b", 10)]
    assert link(arrays, pin={"b": "STRB0"}).region("b").name == "STRB0"
    assert {p.region for p in link(arrays, policy="external").placements} == {"STRB0"}


def test_image_that_does_not_fit_is_refused_with_the_free_words():
    with pytest.raises(LinkError, match=r"'huge' needs 5000 words.*RAM0 256 free"):
        link([ArraySpec("huge", 5000)], sram_words=4096)
    with pytest.raises(LinkError, match="needs 300 words in RAM1"):
        link([ArraySpec("a", 300)], pin={"a": "RAM1"})


@pytest.mark.parametrize("kw, match", [({"policy": "best"}, "policy"),
                                       ({"pin": {"zz": "RAM0"}}, "unknown arrays"),
                                       ({"pin": {"a": "RAM9"}}, "unknown regions")])
def test_bad_link_requests(kw, match):
    with pytest.raises(LinkError, match=match):
        link([ArraySpec("a", 1)], **kw)
