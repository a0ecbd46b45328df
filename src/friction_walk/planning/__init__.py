"""Footstep planning (paper section IV-A): terrain contacts from a friction cloud and the ARA* search.

The search (``ara_star``) knows nothing about feet: it works on any hashable states, so it is tested
on random graphs. ``terrain`` turns a friction cloud into candidate contacts and evaluates a sole
placed on it (height, normal, support, and the conservative friction of DESIGN.md section 4).
"""
