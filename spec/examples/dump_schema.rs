fn main() {
    print!("{}", zerobot_spec::schema::task_schema_text());
}
