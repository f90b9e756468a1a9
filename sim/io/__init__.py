"""What every layer uses to touch files: atomic writes, the named size limits, bounded JSON
reads. Imports the standard library only; learning and mjpath import it too.
"""
