"""Shared service runtime: bootstrap, health, reflection, interceptors, errors, config, codecs."""
