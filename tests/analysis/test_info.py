"""``--info``'s joint line (game/analysis/info.py): counts take the plural
only when they are not 1 ("1 end site", "2 end sites")."""
import numpy as np

from game.analysis import info

import builders


def _head(parents, hidden=()):
    skeleton = builders.skeleton(parents, np.zeros((len(parents), 3)))
    skeleton.hidden[list(hidden)] = True
    return info._joint_lines(builders.model(skeleton))[0]


def test_one_end_site_is_singular():
    assert _head([-1, 0]) == "joints: 2 (1 end site)"


def test_several_end_sites_are_plural():
    assert _head([-1, 0, 0]) == "joints: 3 (2 end sites)"


def test_one_hidden_helper_is_singular():
    assert _head([-1, 0, 1], hidden=[1]) == \
        "joints: 2 (1 end site, 1 hidden FBX helper node folded into their joints)"
