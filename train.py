"""train.py -- the command lives in interrep_mjx/cli/train.py; `python train.py --help` lists its flags."""

from interrep_mjx.cli.train import main

if __name__ == "__main__":
    main()
