"""kanegen's generator: robot description → symbolic model → generated sources.

``__kanegen__`` marks this package as kanegen's: the runtime (``sim``) and the
command line check it, so that another installed package named ``codegen`` that
comes first on ``sys.path`` fails with one clear line instead of a confusing
error deep inside an import (see docs/guide/install.md).
"""

__kanegen__ = True
