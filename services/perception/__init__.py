"""Spatial prior M_s: multi-view RGB-D -> scene cloud, features, instances, scene CGRs."""
