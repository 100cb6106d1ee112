"""Where each group of the parameters goes in the page: one declarative table.

The controls (:mod:`app.panels.controls`) build a widget for every field of
:class:`recs_model.Parameters`, walking the model's ``model_fields``; this table only
says, per group, the title of its folder, its place, whether it is one of the open
folders at the top (``primary``: the scenario and the motors, the controls a user
changes most) or one of the collapsed folders under :data:`ALL_PARAMETERS`, and whether
it describes the car (what "Save my car" writes). A group of the model that the table
does not name yet comes after the named ones under its own title, so a new group or a
new field of :mod:`recs_model.params` is in the page without a change here.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import BaseModel

from recs_model import Parameters


@dataclass(frozen=True)
class Folder:
    """The folder of one group of :class:`~recs_model.Parameters`.

    Attributes
    ----------
    group : str
        The group's field name in ``Parameters`` (``"vehicle"``).
    title : str
        The folder's title on the page (``"Vehicle"``).
    primary : bool
        An open folder of its own at the top of the controls, its fields labelled by
        their short symbols (``V0 [km/h]``); else a collapsed folder in
        :data:`ALL_PARAMETERS`, its fields labelled in words (``Wheelbase l [m]``).
    car : bool
        The group describes the car (it is in "Save my car"); the manoeuvre and the
        numerical settings are not.
    """

    group: str
    title: str
    primary: bool = False
    car: bool = True


FOLDERS: tuple[Folder, ...] = (
    Folder("scenario", "Scenario", primary=True, car=False),
    Folder("motors", "Motors", primary=True),
    Folder("vehicle", "Vehicle"),
    Folder("road", "Road"),
    Folder("resistance", "Driving resistance"),
    Folder("drivetrain", "Drivetrain"),
    Folder("braking", "Braking"),
    Folder("battery", "Battery"),
    Folder("losses", "Losses"),
    Folder("tire", "Tires (Magic Formula)"),
    Folder("controller", "Controller"),
    Folder("simulation", "Simulation", car=False),
)
"""The groups in the order of the page (the primary ones first, as they stand on top);
a group named here that the model does not have (yet) is skipped."""

ALL_PARAMETERS = "All parameters"
"""The collapsed folder holding the folders of the groups that are not primary."""

SUBFOLDERS: dict[str, str] = {"motors.front": "Front motors", "motors.rear": "Rear motors"}
"""Titles of the folders of nested groups, by dotted path (else the field's title)."""

MOTOR_FIELDS = ("resistance_ohm", "torque_constant_nm_per_a", "max_torque_nm",
                "max_power_w")
OPEN_FIELDS: dict[str, tuple[str, ...]] = {"motors.front": MOTOR_FIELDS,
                                           "motors.rear": MOTOR_FIELDS}
"""Nested groups that show only these fields open; the others are in a collapsed
:data:`MORE` folder under them (the motors' ratings and speeds)."""
MORE = "Ratings and speeds"


def title_of(name: str, info=None) -> str:
    """A group's title for a group the table does not name: its field's ``title``, else
    its name in words (``"battery_pack"`` → ``"Battery pack"``)."""
    if info is not None and info.title:
        return info.title
    return name.replace("_", " ").capitalize()


def folders(model: type[BaseModel] = Parameters) -> tuple[Folder, ...]:
    """Every group of ``model`` in the page's order: the table's, then the groups it
    does not name (in the model's order), as non-primary car groups under their titles.

    Examples
    --------
    >>> [f.title for f in folders()][:3]
    ['Scenario', 'Motors', 'Vehicle']
    """
    fields = model.model_fields
    known = {folder.group for folder in FOLDERS}
    listed = tuple(folder for folder in FOLDERS if folder.group in fields)
    extra = tuple(Folder(name, title_of(name, info)) for name, info in fields.items()
                  if name not in known)
    return listed + extra


def car_groups() -> tuple[str, ...]:
    """The groups "Save my car" writes (every group but the manoeuvre and the
    numerics)."""
    return tuple(folder.group for folder in folders() if folder.car)


def is_group(annotation) -> bool:
    """The annotation of a field is a group of fields (a pydantic model)."""
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def field_paths(model: type[BaseModel] = Parameters,
                prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """The path of every field of ``model`` that holds a value (nested groups walked),
    in the model's order: what the page must have a widget for."""
    out: list[tuple[str, ...]] = []
    for name, info in model.model_fields.items():
        if is_group(info.annotation):
            out += field_paths(info.annotation, (*prefix, name))
        else:
            out.append((*prefix, name))
    return out
