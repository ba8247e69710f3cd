# Hands: read the URDF and its sidecar, check them, write the checked model summary.


localrules:
    check_hand,


rule check_hand:
    input:
        sidecar=hand_sidecar,
        files=hand_files,
    output:
        summary="results/hands/{hand}/hand.json",
    log:
        "logs/check_hand/{hand}.log",
    script:
        "../scripts/check_hand.py"
