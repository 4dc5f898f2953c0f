"""The planner's template: the :class:`~synergrasp.model.grasp.Grasp` a grasp file gives every
candidate (hand, synergies, base posture, stiffness, forces, torque limits).

It is built as :func:`synergrasp.io.grasp_file.build_grasp` builds a file's grasp, so that a
planned grasp written as a grasp file and loaded again is the same model (the same torque
limits, joint stiffness and contact stiffness) and re-evaluates to the same quality.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..checks import check_tau_max
from ..errors import GraspFileError, SynergraspError
from ..io.grasp_file import build_grasp, build_hand, build_posture, build_synergies
from ..io.grasp_objects import build_object
from ..model.grasp import ContactSpec, Grasp
from ..model.synergies import SynergyBasis


def template_grasp(gf, base_dir: Path, source: str):
    """The template :class:`Grasp` of a grasp file (hand, synergies, base posture, stiffness,
    forces; its contacts a placeholder never resolved) and the file's object (or None).

    The file's ``[contact_search]`` is not run and its ``[[contacts]]`` are not used (each
    candidate's contacts come from its own closing), but ``[[contacts]]`` are checked as every
    command checks them, so a broken file is an error here too. A per-contact ``stiffness.C_s``
    cannot apply to contacts the planner finds: it is an error (``k_stru`` sets ``C_s``).
    """
    if gf.contact_search is None:
        build_grasp(gf, base_dir, source)  # the file is a valid grasp (its contacts unused)
    if gf.stiffness.C_s is not None:
        raise GraspFileError(
            f"{source}: stiffness.C_s: expected no per-contact compliance when planning (the "
            "planner finds its own contacts, so a c x c matrix cannot apply); remove C_s and "
            "set k_stru (C_s = I / k_stru)"
        )
    try:
        try:
            hand = build_hand(gf.hand)
        except GraspFileError as exc:
            raise GraspFileError(f"{source}: {exc}") from None
        synergies, q_mean = build_synergies(gf, hand, base_dir, source)
        S_full = synergies.S if isinstance(synergies, SynergyBasis) else synergies
        x = build_posture(gf, hand, S_full, q_mean, source)
        file_obj = build_object(gf, base_dir, source)
        centre = file_obj.centre if file_obj is not None else gf.object.centre
        st, fo = gf.stiffness, gf.forces
        # as build_grasp: torque limits from [forces] tau_max, else the model file's effort
        # limits; C_q from [stiffness], else (no k_ss given) the model file's joint stiffness
        tau_max = hand.effort_limits
        if fo.tau_max is not None:
            tau_max = check_tau_max(fo.tau_max, hand.n, "forces.tau_max")
        C_q = None if st.C_q is None else np.array(st.C_q)
        if C_q is None and "k_ss" not in st.model_fields_set and hand.joint_stiffness is not None:
            C_q = np.linalg.inv(hand.joint_stiffness)
        placeholder = ContactSpec("", next(iter(hand.chains.values()))[-1])  # a tree link
        template = Grasp(
            hand,
            x,
            np.asarray(centre, float),
            (placeholder,),
            synergies,
            st.k_stru,
            st.k_ss,
            None,
            C_q,
            fo.mu,
            fo.mu_t,
            fo.f_min,
            fo.f_max,
            np.array(fo.w_E),
            gf.name,
            tau_max=tau_max,
            k_z=st.k_z,
        )
    except GraspFileError:
        raise
    except SynergraspError as exc:
        raise GraspFileError(f"{source}: {exc}") from None
    return template, file_obj
