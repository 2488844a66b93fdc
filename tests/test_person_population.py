"""Receiver profiles: drawn within the documented ranges; bad input is refused by name."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.sim.person import population as pop


def test_drawn_hand_lengths_follow_the_documented_adults():
    rng = np.random.default_rng(0)
    L = np.array([pop.draw_hand_length(rng) for _ in range(4000)])
    lo, hi = pop.HAND_LENGTH_RANGE_M
    assert L.min() >= lo and L.max() <= hi
    # Mixture of women N(174, 9) and men N(189, 10) mm, truncated at 159-205 mm: mean ~181.5 mm.
    assert L.mean() == pytest.approx(0.1815, abs=0.0015)
    sides = [pop.draw_profile(rng).side for _ in range(2000)]
    assert sides.count("left") / len(sides) == pytest.approx(pop.LEFT_HANDED_SHARE, abs=0.02)


def test_profiles_draw_their_behaviour_and_load_rise_of_003():
    rng = np.random.default_rng(1)
    for name in pop.profile_names():
        p = pop.make_profile(name, rng)
        assert 0.4 <= p.rise_s <= 0.6 and p.behaviour in pop.BEHAVIOURS
    assert pop.make_profile("hesitates", rng).behaviour == "hesitates"
    assert pop.make_profile("small-hand", rng).hand_length_m == pop.HAND_LENGTH_RANGE_M[0]
    assert pop.make_profile("reach-grasp-pull", rng).behaviour == "takes"
    seen = {pop.make_profile("population", rng).behaviour for _ in range(200)}
    assert seen == set(pop.BEHAVIOURS)


def test_a_hand_outside_the_documented_range_is_refused():
    with pytest.raises(ValueError, match=r"outside the documented adult range 0.159-0.205 m"):
        pop.PersonProfile(hand_length_m=0.25)
    with pytest.raises(ValueError, match="'right', 'left'"):
        pop.PersonProfile(side="both")


def test_an_unknown_profile_lists_the_valid_ones():
    with pytest.raises(KeyError, match=r"unknown receiver profile 'clumsy'.*'hesitates'.*'typical'"):
        pop.make_profile("clumsy", np.random.default_rng(0))
    with pytest.raises(KeyError, match="valid"):
        pop.profile_from_dict({"hand_size": 0.2})
