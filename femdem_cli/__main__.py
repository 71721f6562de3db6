from femdem_cli.cli import main

main()
