"""Exports of an equipoise model to other dynamics libraries.

Each exporter is its own module (``equipoise.export.pinocchio``, ...) and
imports its library only when called, so none of them is a dependency of the
package.
"""
