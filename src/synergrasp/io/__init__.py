"""Files in and out: grasp files, sweep files, JSON-ready results.

Layer 3 (imports :mod:`synergrasp.hands`, :mod:`synergrasp.forces`, :mod:`synergrasp.objects`,
:mod:`synergrasp.model`
and below). :mod:`.grasp_file` reads (and validates, once) a grasp file into a
:class:`~synergrasp.model.Grasp`; :mod:`.sweep_file` reads a sweep file;
:mod:`.jsonable` turns results into JSON values. :mod:`.grasp_objects` builds a grasp file's
object shape and ``[contact_search]`` (with :mod:`synergrasp.objects`).
"""

from .grasp_file import (
    GraspSetup,
    build_grasp,
    build_grasp_setup,
    load_grasp,
    load_grasp_file,
    load_grasp_setup,
    parse_grasp_file,
)

__all__ = ["build_grasp", "load_grasp", "load_grasp_file", "parse_grasp_file"]
__all__ += ["GraspSetup", "build_grasp_setup", "load_grasp_setup"]
