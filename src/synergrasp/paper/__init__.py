"""The paper's case studies, reconstructed: layouts, studies, the report and its claims.

The top library layer below the CLI (imports everything below; nothing below imports it).
:mod:`.engine` evaluates one synergy selection of a case grasp; :mod:`.layouts` reconstructs the
cherry and the ashtray; :mod:`.studies` runs Section 5's studies; :mod:`.report` writes the
HTML report and the claims table.
"""
