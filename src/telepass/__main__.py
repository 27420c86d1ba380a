from telepass.cli.main import main

main()
