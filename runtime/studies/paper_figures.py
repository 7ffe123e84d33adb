"""The index of the paper's figures in ``summary.json``: for each figure of section 5 (5a, 5b, 6,
7a/b, 9a, 10a), the files that reproduce it, the posture policy it was drawn under, and what
differs from the paper's setup. Pure bookkeeping over the summary that
:func:`impulsekit.studies.paper.run_paper` builds; it computes nothing.
"""

from __future__ import annotations

POLICY_UNSTATED = "the paper does not say how the redundant arm's posture is chosen (the policy here is an explicit choice)"


def _files(summary: dict, *names: str) -> list[str]:
    have = set(summary.get("files", []))
    return [n for n in names if n in have]


def _maps(summary: dict, fig: str, caption: str, mat: str, region: str, stem: str, policies: list[str], main: str) -> dict:
    step = summary["setup"]["human_arm"]["step"]
    return {
        "figure": fig, "caption": caption, "posture_policy": main,
        "files": _files(summary, f"human_arm_{main}_{stem}.png", f"human_arm_{main}_fig5_fig6_surfaces.png", f"human_arm_{main}_{mat}_map.csv"),
        "other_policies": {p: _files(summary, f"human_arm_{p}_{stem}.png", f"human_arm_{p}_{mat}_map.csv") for p in policies if p != main},
        "differs_from_paper": [
            POLICY_UNSTATED,
            f"grid step {step:g} m over the paper's workspace x 0.35..0.65 m, {region}",
            "a heat map with the points the policy cannot reach in grey; the paper's 3-D surface style is the *_fig5_fig6_surfaces.png panel",
        ],
    }


def figure_index(summary: dict, policies: list[str], main: str) -> list[dict]:
    """One entry per figure of the paper.

    Each entry has ``figure``, ``caption``, ``files``, ``posture_policy``, ``differs_from_paper``
    (and ``readings`` for Fig. 10a, which the paper leaves ambiguous).

    Parameters
    ----------
    summary : dict
        The summary of :func:`~impulsekit.studies.paper.run_paper`.
    policies : list of str
        The posture policies studied.
    main : str
        The main policy.

    Returns
    -------
    list of dict
        The figure entries, in the paper's order.
    """
    h, d = summary["human_arm"], next(f for f in summary["findings"] if f["id"] == "d")
    reached = d["posture_policy"]
    pts = " and ".join(f"({p[0]:g}, {p[1]:g})" for p in summary["setup"]["paper_points"].values())
    tb = summary["setup"]["testbed"]
    dual = summary["setup"]["dual_arm"]
    heights = " and ".join(f"{k} y = {v:g} m" for k, v in dual["heights"].items())
    not_reached = "; ".join(f"{p} cannot reach them ({why})" for p, why in d["not_reached"].items())
    return [
        _maps(summary, "5a", "Distribution of External Impulse of Soft Material, (a) upper region", "soft", "y > 0", "fig5a_soft_upper", policies, main),
        _maps(summary, "5b", "Distribution of External Impulse of Soft Material, (b) lower region", "soft", "y < 0", "fig5b_soft_lower", policies, main),
        _maps(summary, "6", "Distribution of External Impulse of Hard Material (Lower Region)", "hard", "y < 0", "fig6_hard_lower", policies, main),
        {
            "figure": "7a/b", "caption": f"Normalized External Impulse Geometry: (a) optimal region, (b) non-optimal region, at {pts} m",
            "posture_policy": reached,
            "files": _files(summary, *[f"human_arm_{p}_fig7_geometry.png" for p in reached]),
            "sensitivity_files": _files(summary, *[f"human_arm_{p}_fig7_sensitivity_geometry.png" for p in policies]),
            "differs_from_paper": [
                POLICY_UNSTATED + f"; drawn under the policies that reach the paper's points ({', '.join(reached) or 'none'})",
                f"the points lie outside the paper's own test workspace (x >= 0.35 m){'; ' + not_reached if not_reached else ''}",
                "the paper does not state the chip's mass for Fig. 7: soft (0.35 kg) for the dashed curve here",
                "Walker's ellipsoid (eq. 15) is drawn beside, scaled to the panel",
                f"the same comparison inside the workspace (x = {summary['setup']['human_arm']['geometry_x']:g} m, best stroke height "
                f"y = {h['best_stroke_y']:.2f} m vs y = {summary['setup']['human_arm']['nonoptimal_y']:g} m) is the sensitivity study "
                "(*_fig7_sensitivity_geometry.png, summary['sensitivity']['d'])",
            ],
        },
        {
            "figure": "9a", "caption": "External Impulse Profile for Soft Material (simulation; dashed: non-optimal, solid: optimal region)",
            "posture_policy": main,
            "files": _files(summary, f"testbed_{main}_fig9a_soft_profiles.png", f"testbed_{main}_soft_optimal_profile.csv",
                            f"testbed_{main}_soft_nonoptimal_profile.csv"),
            "differs_from_paper": [
                POLICY_UNSTATED,
                f"the stroke x {tb['x'][0]:g}..{tb['x'][1]:g} m is a choice: the paper gives the speed ({tb['speed']:g} m/s), "
                f"the period ({tb['period']:g} s) and the heights, not where along x the stroke runs",
                "only the simulated panel (a): (b) and (c) are the paper's measurements (`impulsekit experiment` reads such records)",
            ],
        },
        {
            "figure": "10a", "caption": "External Impulse Profile of Hard Material (simulation and experiment)",
            "posture_policy": main,
            "ambiguity": "the paper's text says Fig. 10 shows the 'dual arm sawing task with hard material', while its experiment "
                         "section describes only the single-arm testbed (Fig. 8, Table 2): both readings are reproduced",
            "files": _files(summary, f"testbed_{main}_fig10a_single_arm_hard_profiles.png", f"{dual['model']}_{main}_fig10a_hard_profiles.png"),
            "readings": [
                {"reading": "single arm: the testbed of section 5.2 sawing hard material (0.7 kg)",
                 "files": _files(summary, f"testbed_{main}_fig10a_single_arm_hard_profiles.png", f"testbed_{main}_hard_optimal_profile.csv",
                                 f"testbed_{main}_hard_nonoptimal_profile.csv"),
                 "differs_from_paper": [POLICY_UNSTATED, f"the stroke x {tb['x'][0]:g}..{tb['x'][1]:g} m is a choice, as for Fig. 9a",
                                        "only the simulated panel (a)"]},
                {"reading": f"dual arm: the bundled {dual['model']} (two Table 1 arms holding one saw) sawing hard material (0.7 kg)",
                 "files": _files(summary, f"{dual['model']}_{main}_fig10a_hard_profiles.png", f"{dual['model']}_{main}_hard_optimal_profile.csv",
                                 f"{dual['model']}_{main}_hard_nonoptimal_profile.csv"),
                 "differs_from_paper": [
                     "the paper gives no dual-arm parameters or testbed: the bundled model is the human arm of Table 1 with a second "
                     "arm welded to the saw (modeling/specs/dual_arm.toml)",
                     f"so the strokes run at the human arm's setup, {summary['setup']['human_arm']['speed']:g} m/s over x "
                     f"{summary['setup']['human_arm']['x'][0]:g}..{summary['setup']['human_arm']['x'][1]:g} m, at the paper's {heights} "
                     "(finding (c) and Fig. 7), not at the testbed's 0.1 m/s and y = -0.25 / -0.35 m",
                     "the left arm takes the single arm's posture under the policy, the right arm follows from the closure; "
                     "the single arm's strokes at the same postures are drawn beside",
                     "only the simulated panel (a)",
                 ]},
            ],
            "differs_from_paper": ["the paper does not say which arm Fig. 10 shows (see ambiguity): each of the two readings lists "
                                   "its own differences"],
        },
    ]
