"""Where each parameter of the paper's lab comes from: a published figure (and
whether it was checked here), or an assumption, with the study that shows
what it changes. Pages of a campaign of the lab list them beside the values
the campaign ran (no network here: nothing is checked against a document on
line, and a figure "as remembered" says so)."""

from __future__ import annotations

import dataclasses as dc


@dc.dataclass(frozen=True)
class Source:
    """One lab parameter's provenance."""

    status: str        # "published, as remembered (not checked here)" or "assumed"
    said: str          # what the figure is, or why the assumption
    measured_by: str   # the study that varies it


LAB_SOURCES: dict[tuple[str, str], Source] = {
    ("arm_effects", "repeatability_mm"): Source(
        "published, as remembered (not checked here)",
        "KUKA's data sheet for the LBR iiwa 14 R820: ISO 9283 pose repeatability +/-0.15 mm",
        "docs/robustness/repeatability; docs/paper_lab_consistency.md"),
    ("arm_effects", "joint_offset_deg"): Source(
        "assumed", "the joint zero error of a factory-calibrated arm, in order of magnitude",
        "docs/robustness/joint_offset"),
    ("arm_effects", "backlash_deg"): Source(
        "assumed",
        "harmonic drives' lost motion is commonly specified at or under 1 arcmin, some "
        "under 30 arcsec: 1 arcmin is the pessimistic end",
        "docs/robustness/backlash; docs/paper_lab_consistency.md"),
    ("arm_effects", "offset_removal_error"): Source(
        "assumed", "the paper names the cause (the final offset removal) and gives no size",
        "docs/paper_lab_causes_report"),
    ("servo", "approach_offset_m"): Source(
        "assumed", "the paper says a vertical offset is kept before the final alignment, "
        "not how large", "docs/paper_lab_causes_report"),
    ("disk", "corner_radius_mm"): Source(
        "assumed",
        "the models' drawing; the cartridge's standard (ECMA-100 / ISO 8860) fixes its "
        "outline, its corner radius not read from the standard's drawing here",
        "docs/robustness/corner_radius"),
}

_UNITS = {"repeatability_mm": " mm", "joint_offset_deg": " deg", "backlash_deg": " deg",
          "approach_offset_m": " m", "corner_radius_mm": " mm", "offset_removal_error": ""}


def lab_sources_markdown(tree: dict) -> list[str]:
    """A table of the lab's parameters, their values in the scenario
    ``tree`` (a campaign's resolved scenario as plain data), and where each
    comes from."""
    from activeeye_drake.scenario import Scenario
    defaults = Scenario()
    lines = ["## The lab's parameters and where they come from", "",
             "| parameter | value | source | what it changes is measured in |",
             "|---|---|---|---|"]
    for (section, key), source in LAB_SOURCES.items():
        value = (tree.get(section) or {}).get(key)
        shown = (f"{getattr(getattr(defaults, section), key):g}{_UNITS[key]} (the default)"
                 if value is None else f"{value:g}{_UNITS[key]}")
        lines.append(f"| `{section}.{key}` | {shown} | {source.status}: {source.said} | "
                     f"{source.measured_by} |")
    return lines + [""]
